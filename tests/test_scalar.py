"""flexarm._scalar's max2/min2/clip give numba's builtin max/min bit for bit (they replace
them in the kernels to save their compiles), NaN, signed zeros and mixed types included."""

from __future__ import annotations

import itertools
import math

import numba
import numpy as np

from flexarm._scalar import clip, max2, min2

VALUES = (-2.5, -1.0, -0.0, 0.0, 1.0, 3.0, math.inf, -math.inf, math.nan)


@numba.njit
def _builtin(a, b):
    return max(a, b), min(a, b), min(max(a, -b), b)


@numba.njit
def _ours(a, b):
    return max2(a, b), min2(a, b), clip(a, -b, b)


def _bits(v):
    return np.float64(v).tobytes() if isinstance(v, float) else v


def test_floats_bit_for_bit_with_numba_builtins():
    for a, b in itertools.product(VALUES, repeat=2):
        want, got = _builtin(a, b), _ours(a, b)
        assert [_bits(v) for v in got] == [_bits(v) for v in want], (a, b, got, want)


def test_mixed_and_integer_arguments_keep_numba_types():
    for a, b in ((1, 2.5), (2.5, 1), (3, 1), (-4, 7), (1, math.nan)):
        want, got = _builtin(a, b), _ours(a, b)
        assert [type(v) for v in got] == [type(v) for v in want], (a, b)
        assert [_bits(v) for v in got] == [_bits(v) for v in want], (a, b)


def test_nan_order_is_pythons():
    # a NaN first is kept, a NaN second is dropped: Python's max(a, b) and numba's
    assert math.isnan(_ours(math.nan, 1.0)[0]) and _ours(1.0, math.nan)[0] == 1.0
    assert math.isnan(max(math.nan, 1.0)) and max(1.0, math.nan) == 1.0
