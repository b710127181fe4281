"""Python's ``max`` and ``min`` of two numbers for compiled code, without numba's builtins.

numba types a call of its builtin ``max`` or ``min`` by trying each of its overloads, then
compiles one implementation per pair of argument types: about a tenth of a second each,
eight of them in the paper-08 kernel's cold compile. These two are one select each,
inlined where they are called (their IR is a single block).

The results are numba's (and Python's) bit for bit: numba's ``max(a, b)`` is
``b if b > a else a`` and ``min(a, b)`` is ``b if b < a else a``, the operands taken in
their common type, so a NaN in ``a`` is kept and a NaN in ``b`` is not.
``tests/test_scalar.py`` pins them against the builtins.
"""

from __future__ import annotations

from ._jit import njit


@njit(cache=True, inline="always")
def max2(a, b):
    """``max(a, b)``: ``b`` when ``b > a``, else ``a``."""
    return b if b > a else a


@njit(cache=True, inline="always")
def min2(a, b):
    """``min(a, b)``: ``b`` when ``b < a``, else ``a``."""
    return b if b < a else a


@njit(cache=True, inline="always")
def clip(v, lo, hi):
    """``min(max(v, lo), hi)``."""
    return min2(max2(v, lo), hi)
