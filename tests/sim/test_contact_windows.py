"""``metrics.t_c = "contact"``: the eq. (54) windows follow the first contact in the
single-run kernel, the trace replay and both batch kernels (one accumulator,
sim/_online_metrics.py), against a hand computation over the trace; a fixed t_c is
unchanged bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario, scenario_metrics
from flexarm.sim._online_metrics import METRIC_NAMES, metrics_from_accumulator
from flexarm.sim.batch import simulate_batch
from flexarm.sim.engine import metric_config

D = 180.0 / math.pi


@pytest.fixture(scope="module")
def late():
    """The surface at 20°: the tip reaches it before the trajectory's t_c = 3 s."""
    base = load_scenario("paper-08")
    s = apply_overrides(base, ["sim.duration=6.0", "plant.environment.surface_angle_deg=20",
                               "metrics.t_c=contact"])
    return s, run_scenario(s)


def test_single_run_windows_follow_the_contact_by_hand(late):
    s, r = late
    t = r.t
    T, t_f, t_p = s.sim.sample_time, s.sim.duration, s.metrics.t_p
    t_contact = next(e.time for e in r.events if e.kind == "contact")
    assert abs(t_contact - 3.0) > 0.05  # not the scenario's fixed t_c
    tol = 1e-6 * T
    track = (np.asarray(r["theta_d"]) - np.asarray(r["tip_angle"])) * D
    pos = np.sum(track[t <= t_contact + tol] ** 2)
    f_d = s.controller.desired_force
    start = max(t_p, t_contact)
    frc = np.sum((f_d - np.asarray(r["contact_force"])[t >= start - tol]) ** 2)
    m = scenario_metrics(s, r)
    assert m.t_contact_s == t_contact
    assert m.e_p_deg == pytest.approx(math.sqrt(pos * T / t_f), rel=1e-12)
    assert m.e_f_N == pytest.approx(math.sqrt(frc * T / t_f), rel=1e-12)
    # the kernel's own accumulator (run_scenario passes the scenario's windows) agrees
    mc = metric_config(s.plant, _p(s), s.controller,
                       tuple(s.controller.internal_names), s.sim, ("contact", t_p))
    online = metrics_from_accumulator(r.kernel_metrics, mc, T)
    assert online["e_p_deg"] == m.e_p_deg and online["e_f_N"] == m.e_f_N
    fixed = scenario_metrics(s.model_copy(update={"metrics": s.metrics.model_copy(
        update={"t_c": 3.0})}), r)
    assert fixed.e_p_deg != m.e_p_deg


def _p(s):
    from flexarm.plant.model import plant_vector

    return plant_vector(s.plant)


@pytest.mark.parametrize("kernel", ["lockstep", "reference"])
def test_batch_windows_follow_the_contact(late, kernel):
    s, r = late
    base = load_scenario("paper-08")
    plants = [s.plant, base.plant]  # contact before 3 s, and at ≈ 3 s
    ctrls = [s.controller, base.controller]
    contact = simulate_batch(plants, ctrls, s.sim, metric_windows=("contact", 4.5),
                             kernel=kernel, parallel=False)
    fixed = simulate_batch(plants, ctrls, s.sim, metric_windows=(3.0, 4.5), kernel=kernel,
                           parallel=False)
    single = scenario_metrics(s, r).to_dict()
    for key in METRIC_NAMES:  # the batch row is the single run's, bit for bit
        a, b = contact.metrics[key][0], single[key]
        assert (b is None and math.isnan(a)) or a == b, key
    assert contact.metrics["e_p_deg"][0] != fixed.metrics["e_p_deg"][0]
    # a fixed t_c through the same kernel: the trace replay with t_c = 3 s, bit for bit
    s3 = s.model_copy(update={"metrics": s.metrics.model_copy(update={"t_c": 3.0})})
    replay3 = scenario_metrics(s3, r).to_dict()
    for key in METRIC_NAMES:
        a, b = fixed.metrics[key][0], replay3[key]
        assert (b is None and math.isnan(a)) or a == b, key
