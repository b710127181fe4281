"""The compiled kernel, the Python loop and the SciPy checking path tell the same story.

Scenario: paper preset (λ = 0.8), PaperTrajectory (eq. 56), PD on θm with k_p = 200,
k_d = 20, T = 1 ms, 5.5 s. Events (all four kinds): breakaway 0.025 s, contact 3.0702 s,
separation 3.1869 s, contact 3.3351 s, then stop/breakaway pairs from 4.518 s to 5.136 s.

Measured agreement, compiled vs checking (max |Δ| / max |signal|):

==========  ============  ===========  ===========
sub-steps   worst signal  value        event times
==========  ============  ===========  ===========
2 (auto)    contact_rate  5.2e-7       6.3e-10 s
4           contact_rate  3.2e-8       5.0e-11 s
8           contact_rate  2.0e-9       3.8e-12 s
==========  ============  ===========  ===========

(motor/tip angles agree to ~1e-12 already at the default; the massless contact point's rate
is the hardest signal.) The error falls 16× per halving of h: RK4's fourth order.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.control.pd import PDController
from flexarm.control.trajectory import PaperTrajectory, trajectory
from flexarm.errors import ParameterError
from flexarm.params import SimSettings, plant_preset
from flexarm.plant.layout import Y_DTHM, Y_THM
from flexarm.sim.engine import simulate

STATE_SIGNALS = ("motor_angle", "motor_rate", "tip_angle", "tip_rate", "contact_angle")
OUTPUT_SIGNALS = ("contact_rate", "contact_force", "coupling_torque", "command_voltage",
                  "applied_voltage")
ALL_KINDS = {"contact", "separation", "stop", "breakaway"}

PLANT = plant_preset("paper", contact_ratio=0.8)
CONTROLLER = PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory())
DURATION = 5.5


def _run(method, substeps=None):
    return simulate(PLANT, CONTROLLER, SimSettings(duration=DURATION, substeps=substeps),
                    method=method).raise_for_status()


@pytest.fixture(scope="module")
def checking():
    return _run("checking")  # ~1.6 s


def _worst_signal_error(a, b, names=STATE_SIGNALS + OUTPUT_SIGNALS):
    errs = {n: np.max(np.abs(a[n] - b[n])) / np.max(np.abs(b[n])) for n in names}
    worst = max(errs, key=errs.get)
    return errs[worst], worst


def _event_time_error(a, b):
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    return max(abs(x.time - y.time) for x, y in zip(a.events, b.events, strict=False))


def test_scenario_exercises_every_event_kind(checking):
    assert {e.kind for e in checking.events} == ALL_KINDS
    assert len(checking.events) == 11
    assert checking.contact_time == pytest.approx(3.0702, abs=1e-3)


def test_compiled_matches_checking_with_default_substeps(checking):
    fast = _run("compiled")
    assert fast.substeps == 2  # h·|λ_max| ≤ 0.25 with |λ_max| = 255 s⁻¹
    np.testing.assert_array_equal(fast["contact"], checking["contact"])
    np.testing.assert_array_equal(fast["slip"], checking["slip"])
    err, worst = _worst_signal_error(fast, checking)
    assert err < 1e-6, worst  # measured 5.2e-7 (contact_rate)
    state_err, worst = _worst_signal_error(fast, checking, STATE_SIGNALS)
    assert state_err < 1e-7, worst  # measured 1.6e-8 (tip_rate)
    assert _event_time_error(fast, checking) < 1e-6  # measured 6.3e-10 s


def test_compiled_converges_to_checking_at_fourth_order(checking):
    err4, _ = _worst_signal_error(_run("compiled", 4), checking)
    err8, worst = _worst_signal_error(_run("compiled", 8), checking)
    assert err8 < 1e-8, worst  # measured 2.0e-9
    assert 10 < err4 / err8 < 25  # measured 16.4 (RK4: 2⁴)
    assert _event_time_error(_run("compiled", 8), checking) < 1e-9  # measured 3.8e-12 s


def test_compiled_and_python_paths_identical():
    fast, loop = _run("compiled"), _run("python")
    for name in fast.signals:
        np.testing.assert_allclose(loop[name], fast[name], rtol=0,
                                   atol=1e-12 * max(1.0, np.max(np.abs(fast[name]))))
    for name in fast.internals:
        np.testing.assert_allclose(loop[name], fast[name], rtol=0, atol=1e-12)
    assert [e.kind for e in loop.events] == [e.kind for e in fast.events]
    np.testing.assert_allclose([e.time for e in loop.events], [e.time for e in fast.events],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(loop.final_state, fast.final_state, rtol=0, atol=1e-12)


class PlainPD:
    """A user's Python controller: the same PD law, written without the package's kernel."""

    def __init__(self, kp, kd):
        self.kp, self.kd = kp, kd
        self.tr = PaperTrajectory().vector()

    def step(self, k, t, y):
        thd, dthd, _ = trajectory(self.tr, t)
        return self.kp * (thd - y[Y_THM]) + self.kd * (dthd - y[Y_DTHM])


def test_plain_python_controller_runs_on_python_and_checking_paths(checking):
    settings = SimSettings(duration=DURATION)
    loop = simulate(PLANT, PlainPD(200.0, 20.0), settings, method="python").raise_for_status()
    fast = _run("compiled")
    err, worst = _worst_signal_error(loop, fast)
    assert err < 1e-12, worst
    short = SimSettings(duration=0.5)
    chk = simulate(PLANT, PlainPD(200.0, 20.0), short, method="checking").raise_for_status()
    for name in STATE_SIGNALS:
        np.testing.assert_allclose(chk[name], checking[name][:501], rtol=0,
                                   atol=1e-12 * max(1.0, np.max(np.abs(checking[name]))))
    with pytest.raises(ParameterError, match="compiled controller"):
        simulate(PLANT, PlainPD(200.0, 20.0), short, method="compiled")


def test_plant_vector_with_edited_contact_ratio_equals_plant_params():
    from flexarm.plant.layout import P_LAM
    from flexarm.plant.lumped import plant_array

    other = PLANT.replace(environment=dict(PLANT.environment.model_dump(), contact_ratio=0.5))
    p = plant_array(PLANT)
    p[P_LAM] = 0.5
    settings = SimSettings(duration=4.0)
    edited = simulate(PLANT, CONTROLLER, settings, plant_vector=p).raise_for_status()
    direct = simulate(other, CONTROLLER, settings).raise_for_status()
    assert edited.substeps == direct.substeps
    err, worst = _worst_signal_error(edited, direct)
    assert err < 1e-12, worst
    assert edited.plant.environment.contact_ratio == 0.5  # the plant that ran


def test_plant_vector_run_records_its_plant_and_settling_metric():
    """Regression: a run given plant_vector recorded `plant` (λ = 0.8), not the vector that
    ran (λ = 0.7), so λ̂ → 0.7 was compared with 0.8 and its settling time came out NaN."""
    from flexarm.analysis.metrics import paper_metrics
    from flexarm.control.apidsmc import APIDSMC
    from flexarm.plant.layout import P_LAM
    from flexarm.plant.lumped import plant_array

    p = plant_array(PLANT)
    p[P_LAM] = 0.7
    ctrl = APIDSMC(nominal=PLANT)
    settings = SimSettings(duration=7.0)
    edited = simulate(PLANT, ctrl, settings, plant_vector=p).raise_for_status()
    assert edited.plant.environment.contact_ratio == 0.7
    m = paper_metrics(edited)
    assert 4.0 < m.lambda_settle_s < 7.0
