"""Trajectories are data (piecewise quadratics): the paper's eq. (56) and a user's own."""

import math

import numpy as np
import pytest

from flexarm.control.trajectory import (
    PaperTrajectory,
    PiecewiseTrajectory,
    RampTrajectory,
    evaluate,
)


def test_paper_trajectory_is_eq_56():
    t = np.linspace(-0.5, 5.0, 1101)
    th, dth, ddth = evaluate(PaperTrajectory(), t)
    deg = np.where(t < 0, 0.0, np.where(t < 1, 5 * t**2, np.where(
        t < 3, 10 * t - 5, np.where(t < 4, 10 * (4 * t - t**2 / 2) - 50, 30.0))))
    np.testing.assert_allclose(th, np.radians(deg), rtol=1e-14, atol=1e-15)
    rate = np.where(t < 0, 0, np.where(t < 1, 10 * t, np.where(t < 3, 10, np.where(
        t < 4, 10 * (4 - t), 0))))
    np.testing.assert_allclose(dth, np.radians(rate), rtol=1e-14, atol=1e-15)
    assert evaluate(PaperTrajectory(), 3.0)[0][0] == pytest.approx(math.radians(25.0))


def test_a_users_piecewise_trajectory_runs_without_compiled_code():
    ramp = RampTrajectory(start=0.1, end=0.3, t_start=1.0, t_end=2.0)
    mine = PiecewiseTrajectory(pieces=[(1.0, 0.1, 0.2, 0.0), (2.0, 0.3, 0.0, 0.0)])
    t = np.linspace(0.0, 3.0, 301)
    for a, b in zip(evaluate(ramp, t), evaluate(mine, t), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-16)
    bump = PiecewiseTrajectory(pieces=[(0.0, 0.0, 0.0, 0.5)])  # θd = t²/2
    th, dth, ddth = evaluate(bump, [2.0])
    assert (th[0], dth[0], ddth[0]) == (2.0, 2.0, 1.0)


def test_bad_pieces_are_refused():
    from flexarm.errors import ParameterError

    with pytest.raises(ParameterError, match="increasing start times"):
        PiecewiseTrajectory(pieces=[(1.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0, 0.0)])
