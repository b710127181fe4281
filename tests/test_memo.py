"""flexarm._memo.by_identity: the same object, not an equal one; copies of arrays."""

from __future__ import annotations

import numpy as np

from flexarm._memo import by_identity
from flexarm.control.trajectory import ConstantTrajectory


def test_remembers_by_identity_and_returns_copies():
    calls = []

    @by_identity(maxsize=2)
    def vec(obj):
        calls.append(obj)
        return np.array([obj.angle])

    a, b = ConstantTrajectory(angle=0.0), ConstantTrajectory(angle=-0.0)
    assert a == b  # equal models …
    va, vb = vec(a), vec(b)
    assert np.signbit(vb[0]) and not np.signbit(va[0])  # … their own results
    va[0] = 5.0  # the caller may write into what it got
    assert vec(a)[0] == 0.0 and len(calls) == 2
    vec(ConstantTrajectory(angle=1.0))  # a third object: the least recently used (b) goes
    vec(a)
    assert len(calls) == 3
    vec(b)
    assert len(calls) == 4


def test_trajectory_vectors_are_the_specs_own():
    spec = ConstantTrajectory(angle=-0.0)
    v = spec.vector()
    assert np.signbit(v[2]) and v is not spec.vector()  # [n, t_start, a, b, c, …]
