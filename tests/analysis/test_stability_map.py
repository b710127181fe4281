"""Stability map over true-plant parameters (batch kernel) with the linearised boundary."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.analysis.stability_map import (
    VERDICTS,
    scaled_plant,
    stability_map,
    stability_map_figure,
)
from flexarm.errors import ParameterError
from flexarm.io.scenario import load_scenario

GAINS = {"K_P": 17.4, "K_I": 1.0, "K_D": 19.1, "lambda_hat": 0.8}  # ≈ paper-08 at t_f


def test_scaled_plant():
    p = load_scenario("paper-08").plant
    q = scaled_plant(p, {"J": 2.0, "v": 0.5, "m": 1.5})
    assert q.motor.inertia == pytest.approx(2.0 * p.motor.inertia)
    assert q.motor.viscous_friction == pytest.approx(0.5 * p.motor.viscous_friction)
    assert q.link.tip_mass == pytest.approx(1.5 * p.link.tip_mass)
    assert q.link.stiffness == p.link.stiffness
    with pytest.raises(ParameterError, match="axis"):
        scaled_plant(p, {"c": 2.0})
    with pytest.raises(ParameterError, match="> 0"):
        scaled_plant(p, {"v": 0.0})


def test_small_map_flags_the_low_v_limit_cycle():
    """v = 0.7 v_nom ends in the saturated limit cycle, v = v_nom and 1.3 v_nom do not
    (the nonlinear runs); the linearised contact loop is stable at all three."""
    s = load_scenario("paper-08")
    sm = stability_map(s, "J", "v", x_factors=[0.8, 1.25], y_factors=[0.7, 1.0, 1.3],
                       gains=GAINS, threads=1)
    assert sm.verdict.shape == (3, 2)
    assert [VERDICTS[i] for i in sm.verdict[:, 0]] == ["limit_cycle", "stable", "stable"]
    assert np.all(sm.time_saturated_s[0] > 1.0) and np.all(sm.time_saturated_s[1:] < 1.0)
    assert np.all(sm.linear_abscissa < 0) and np.all(sm.linear_abscissa_outside < 0)
    assert sm.agreement("band") == pytest.approx(4 / 6)
    assert len(stability_map_figure(sm).axes) == 1
    with pytest.raises(ParameterError, match="axes"):
        stability_map(s, "v", "v", x_factors=[1, 2], y_factors=[1, 2], gains=GAINS)


@pytest.mark.slow
def test_full_map_40x40():
    """The issue's map: 40 × 40 runs over (J, v); the limit cycle sets in below v ≈ 0.85–0.95
    v_nom for every J, where the linearised contact loop is still stable."""
    s = load_scenario("paper-08")
    sm = stability_map(s, "J", "v", x_factors=np.linspace(0.5, 2.0, 40),
                       y_factors=np.linspace(0.5, 1.5, 40))
    assert sm.verdict.size == 1600
    for j in range(40):
        first_stable = sm.y_factors[np.argmax(sm.verdict[:, j] == 0)]
        assert 0.8 <= first_stable <= 0.95
    assert np.all(sm.linear_abscissa < 0)
