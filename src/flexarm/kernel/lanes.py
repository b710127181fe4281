"""Structure-of-arrays lanes for the lockstep batch kernel (:mod:`flexarm.sim._lockstep`).

A block of up to S variants keeps each tuple-valued quantity (the state, the interval
constants) in one flat float buffer, slot i of lane l at ``B[(r0 + i)·S + l]`` for the
quantity's first row r0: slot i of every lane is contiguous, and every access of the lane
loop is to one array at offsets that differ by constants (S is a compile-time constant of
the kernel), so LLVM proves the lanes independent without run-time alias checks and
vectorises the loop. These helpers move a tuple between registers and one lane's column,
written out element by element for the tuple's length (``overload`` s, as
:mod:`flexarm._tuples`): no array views (no reference counting) inside the lane loop.

Only tuples of float64 have a column form (:func:`float_slots` > 0); a model whose
constants hold anything else (the beam's scratch arrays) keeps them out of the lanes and
the lockstep kernel rebuilds them per lane instead.
"""

from __future__ import annotations

from numba import types
from numba.extending import overload

#: lanes per block: the stride of a block's buffer, a compile-time constant (a block may
#: use fewer lanes)
LANES = 16


def float_count(t):
    """Length of a tuple type whose every element is float64, else None."""
    if isinstance(t, types.UniTuple):
        return t.count if t.dtype == types.float64 else None
    if isinstance(t, types.Tuple) and len(t) > 0:
        return len(t) if all(e == types.float64 for e in t.types) else None
    return None


def returned_type(fn, argtypes: tuple):
    """The numba type compiled function ``fn`` returns for argument types ``argtypes``
    (compiled, or loaded from the cache, for them), or None when it cannot be compiled for
    them alone (a hook that needs more context)."""
    try:
        fn.compile(argtypes)
    except Exception:
        return None
    return next((s.return_type for s in fn.nopython_signatures
                 if tuple(s.args) == tuple(argtypes)), None)


def _compile(name: str, args: str, lines: list[str]):
    namespace: dict = {}
    body = "".join(f"    {s}\n" for s in lines) or "    pass\n"
    exec(f"def {name}({args}):\n{body}", namespace)
    return namespace[name]


def float_slots(proto):  # pragma: no cover - replaced in compiled code
    """The number of column slots of tuple ``proto`` (its length if all float64, else 0)."""
    raise NotImplementedError("float_slots is for compiled code")


def lane_get(B, S, r0, l, proto):  # pragma: no cover - replaced in compiled code
    """The tuple (B[r0·S + l], B[(r0 + 1)·S + l], …) of proto's length (proto itself when
    it has no column form)."""
    raise NotImplementedError("lane_get is for compiled code")


def lane_put(B, S, r0, l, v):  # pragma: no cover - replaced in compiled code
    """B[(r0 + i)·S + l] = v[i] for every slot of tuple v (nothing when v has no column
    form)."""
    raise NotImplementedError("lane_put is for compiled code")


def lane_select(B, S, r0, l, keep, y, x):  # pragma: no cover - replaced in compiled code
    """B[(r0 + i)·S + l] = y[i] if keep else x[i]: a store without a branch (nothing when x
    has no column form)."""
    raise NotImplementedError("lane_select is for compiled code")


@overload(float_slots, inline="always")
def _ov_float_slots(proto):
    n = float_count(proto) or 0
    return _compile("float_slots_impl", "proto", [f"return {n}"])


@overload(lane_get, inline="always")
def _ov_lane_get(B, S, r0, l, proto):
    n = float_count(proto)
    if n is None:
        return _compile("lane_get_impl", "B, S, r0, l, proto", ["return proto"])
    items = "".join(f"B[(r0 + {i}) * S + l], " for i in range(n))
    return _compile("lane_get_impl", "B, S, r0, l, proto", [f"return ({items})"])


@overload(lane_put, inline="always")
def _ov_lane_put(B, S, r0, l, v):
    n = float_count(v)
    lines = [f"B[(r0 + {i}) * S + l] = v[{i}]" for i in range(n or 0)]
    return _compile("lane_put_impl", "B, S, r0, l, v", lines)


@overload(lane_select, inline="always")
def _ov_lane_select(B, S, r0, l, keep, y, x):
    n = float_count(x)  # no column form: nothing stored (as lane_put)
    lines = [f"B[(r0 + {i}) * S + l] = y[{i}] if keep else x[{i}]" for i in range(n or 0)]
    return _compile("lane_select_impl", "B, S, r0, l, keep, y, x", lines)
