"""The paper's nominal scenarios (§6.1, §6.6, Table III) with explicit tolerances.

The pinned numbers were measured on this code (spec defaults: Γ_c = 1 N·m,
θe = 25°, unilateral contact, α = 2e-4 per ms, λ̂(0) = 0.5); they are regression
pins, not the paper's values — those are compared in ``test_table3_shape``.
"""

from __future__ import annotations

import math

import pytest

from flexarm.analysis.metrics import paper_metrics
from flexarm.control.apidsmc import APIDSMC
from flexarm.params import SimSettings, plant_preset
from flexarm.sim.engine import simulate

from flexarm.analysis.metrics import TABLE_III

#: Table III as the package reads it (e_p [deg], e_f [N], RMSE, RMSV [V]) (spec §6)
TABLE3 = {obs: tuple(TABLE_III["with_do" if obs else "without_do"][k]
                     for k in ("e_p_deg", "e_f_N", "rmse", "rmsv_V")) for obs in (True, False)}

#: measured here: (e_p, e_f, RMSV, force_final) per (λ, observer)
PINNED = {
    (0.8, True): (0.12350, 0.29701, 1.96932, 20.15305),
    (0.8, False): (0.31246, 0.27193, 2.11336, 19.91503),
    (0.7, True): (0.12361, 1.37660, 1.88674, 20.17798),
    (0.7, False): (0.31246, 1.68547, 1.99428, 20.10324),
}


@pytest.fixture(scope="module")
def runs():
    out = {}
    for lam in (0.8, 0.7):
        plant = plant_preset("paper", contact_ratio=lam)
        for observer in (True, False):
            r = simulate(plant, APIDSMC(nominal=plant, observer=observer),
                         SimSettings(duration=10.0))
            out[lam, observer] = (r, paper_metrics(r))
    return out


@pytest.mark.parametrize("key", sorted(PINNED))
def test_pinned_metrics(runs, key):
    r, m = runs[key]
    assert r.status == "completed"
    e_p, e_f, rmsv, f_end = PINNED[key]
    assert m.e_p_deg == pytest.approx(e_p, rel=1e-3)
    assert m.e_f_N == pytest.approx(e_f, rel=1e-3)
    assert m.rmsv_V == pytest.approx(rmsv, rel=1e-3)
    assert m.force_final_N == pytest.approx(f_end, rel=1e-4)


@pytest.mark.parametrize("lam", [0.8, 0.7])
def test_paper_claims_with_observer(runs, lam):
    r, m = runs[lam, True]
    # §6.1: the voltage never saturates the ±10 V amplifier
    assert m.u_max_V < 10.0 and m.time_saturated_s == 0.0
    # the force ends within 1 % of F_d = 20 N
    assert abs(m.force_final_N - 20.0) < 0.2
    # λ̂ ends within 0.01 of λ
    assert abs(m.lambda_hat_final - lam) < 0.01
    # contact happens near t = 3 s, where θd = θe = 25°
    assert 2.9 < m.t_contact_s < 3.1


@pytest.mark.parametrize("lam", [0.8, 0.7])
def test_observer_lowers_position_error(runs, lam):
    with_do, without = runs[lam, True][1], runs[lam, False][1]
    assert with_do.e_p_deg < 0.5 * without.e_p_deg
    assert with_do.free_tracking_error_max_deg < without.free_tracking_error_max_deg
    assert with_do.rmsv_V < without.rmsv_V


def test_table3_shape(runs):
    """Table III's ordering: with DO below without DO in e_p, RMSE and RMSV.

    Honest differences (see the closing note): our e_p and RMSV with DO are of the
    paper's order (0.12° vs 0.31°, 1.97 V vs 1.86 V at λ = 0.8), but our baseline
    without DO is far better than the paper's (RMSV 2.1 V vs 7.9 V), and at λ = 0.8
    our e_f is slightly *lower* without the observer (0.272 vs 0.297 N).
    """
    for lam in (0.8, 0.7):
        a, b = runs[lam, True][1], runs[lam, False][1]
        assert a.e_p_deg < b.e_p_deg and a.rmse < b.rmse and a.rmsv_V < b.rmsv_V
    m = runs[0.8, True][1]
    assert m.rmsv_V == pytest.approx(TABLE3[True][3], rel=0.1)  # within 10 % of 1.8618 V
    assert math.isclose(runs[0.8, False][1].e_f_N, 0.27193, rel_tol=1e-3)
