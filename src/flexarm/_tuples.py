"""Element-wise arithmetic on fixed-length float tuples inside compiled code.

The integrators keep a plant's state in a ``UniTuple(float64, n)``: local scalars that
LLVM holds in registers, of any length n, without an array per RK4 stage. numba has no
element-wise tuple arithmetic, so these helpers are ``overload`` s that write, for the
tuple length they are typed with, the unrolled expression (``x[0] + a*k[0], ...``) once;
numba caches the result with the caller like any other inlined function.

Each helper's operation order is fixed and documented: the integrator's results are
pinned bit for bit in tests.
"""

from __future__ import annotations

from numba import types
from numba.extending import overload

from ._numba_internals import to_fixed_tuple as _fixed_tuple

to_fixed_tuple = _fixed_tuple()


def _compile(name: str, args: str, body: str):
    namespace: dict = {"to_fixed_tuple": to_fixed_tuple}
    exec(f"def {name}({args}):\n    return {body}\n", namespace)
    return namespace[name]


def _count(x):
    if isinstance(x, types.UniTuple):
        return x.count
    if isinstance(x, types.Tuple) and len(x) == 0:
        return 0
    return None


def axpy(x, a, k):  # pragma: no cover - replaced in compiled code
    """x + a·k, element by element (x, k tuples of one length; a a scalar)."""
    raise NotImplementedError("axpy is for compiled code")


def rk4_sum(x, h6, k1, k2, k3, k4):  # pragma: no cover - replaced in compiled code
    """x + h6·(k1 + 2·k2 + 2·k3 + k4), element by element (the RK4 update, h6 = h/6)."""
    raise NotImplementedError("rk4_sum is for compiled code")


def from_array(a, like):  # pragma: no cover - replaced in compiled code
    """The first len(like) entries of array a as a tuple of like's length."""
    raise NotImplementedError("from_array is for compiled code")


def into_array(x, a):  # pragma: no cover - replaced in compiled code
    """Write tuple x into a[0:len(x)]."""
    raise NotImplementedError("into_array is for compiled code")


@overload(axpy, inline="always")
def _ov_axpy(x, a, k):
    n = _count(x)
    if n is None:
        return None
    body = "(" + "".join(f"x[{i}] + a * k[{i}], " for i in range(n)) + ")"
    return _compile("axpy_impl", "x, a, k", body)


@overload(rk4_sum, inline="always")
def _ov_rk4_sum(x, h6, k1, k2, k3, k4):
    n = _count(x)
    if n is None:
        return None
    body = "(" + "".join(
        f"x[{i}] + h6 * (k1[{i}] + 2.0 * k2[{i}] + 2.0 * k3[{i}] + k4[{i}]), "
        for i in range(n)) + ")"
    return _compile("rk4_sum_impl", "x, h6, k1, k2, k3, k4", body)


@overload(from_array, inline="always")
def _ov_from_array(a, like):
    n = _count(like)
    if n is None:
        return None
    return _compile("from_array_impl", "a, like", f"to_fixed_tuple(a[:{n}], {n})")


@overload(into_array, inline="always")
def _ov_into_array(x, a):
    n = _count(x)
    if n is None:
        return None
    namespace: dict = {}
    lines = "".join(f"    a[{i}] = x[{i}]\n" for i in range(n))
    exec(f"def into_array_impl(x, a):\n{lines}    return None\n", namespace)
    return namespace["into_array_impl"]
