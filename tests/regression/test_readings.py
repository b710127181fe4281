"""Each reading of the spec is one option away, and each behaves as the spec says (§2–§7).

Every case is ``paper-08`` with one override of the true plant or the controller, applied
as a study does (:func:`flexarm.io.perturber.perturb`: the controller keeps its model); the
assertions are the spec's qualitative statements turned into thresholds that the default
reading passes and the other reading fails (measured values in comments).
"""

from __future__ import annotations

import pytest

from flexarm.io.perturber import perturb
from flexarm.io.scenario import load_scenario, run_scenario, scenario_metrics

BASE = load_scenario("paper-08")


def _run(*overrides):
    s = perturb(BASE, overrides) if overrides else BASE
    r = run_scenario(s)
    assert r.status == "completed", r.message
    return r, scenario_metrics(s, r).to_dict()


@pytest.fixture(scope="module")
def base():
    return _run()


def test_default_reading_regulates_the_force_without_saturating(base):
    r, m = base
    assert m["time_saturated_s"] == 0.0 and m["u_max_V"] < 8.0          # 6.16 V
    assert abs(m["force_final_N"] - 20.0) < 0.2                          # 20.15 N


@pytest.mark.parametrize("feedforward", ["abs", "none"])
def test_eq36_absolute_value_or_no_feedforward_breaks_the_loop(feedforward):
    """Spec §5: the printed −|θ̇er| 'breaks the loop' (saturates, force lost)."""
    _, m = _run(f"controller.feedforward='{feedforward}'")
    assert m["time_saturated_s"] > 5.0                                   # 8.6 s
    assert abs(m["force_error_final_pct"]) > 50.0                        # F 45 N / 109 N


def test_feeding_back_the_motor_angle_regulates_about_half_the_force():
    """Spec §5: eq. (27) literally (y = θm) regulates about half the desired force."""
    _, m = _run("controller.controlled_angle='motor'")
    assert 0.35 * 20.0 < m["force_final_N"] < 0.65 * 20.0                # 10.03 N


def test_ideal_force_sensor_gives_the_same_regulation(base):
    _, m = _run("controller.force_source='sensor'")
    assert abs(m["force_final_N"] - base[1]["force_final_N"]) < 0.2      # 20.11 vs 20.15 N
    # e_p differs only over [t_contact, t_c] = [2.967, 3] s, where the force source matters
    assert m["e_p_deg"] == pytest.approx(base[1]["e_p_deg"], rel=1e-4)   # 0.123501 vs 0.123500


def test_bilateral_contact_never_separates(base):
    assert base[1]["n_separations"] >= 1                                 # unilateral: 2
    r, m = _run("plant.environment.contact_law='bilateral'")
    assert m["n_separations"] == 0
    assert len(r.event_times("separation")) == 0


def test_coulomb_level_separates_observer_from_baseline():
    """Spec §7: without DO, Γ_c above ≈ 1.5 N·m gives a saturated limit cycle; with DO not."""
    _, with_do = _run("plant.friction.coulomb_torque=2.0")
    _, without = _run("plant.friction.coulomb_torque=2.0", "controller.observer=false")
    assert abs(with_do["force_final_N"] - 20.0) < 0.5                    # 20.02 N
    assert with_do["time_saturated_s"] < 0.5                             # 0.04 s
    assert without["time_saturated_s"] > 3.0                             # 7.3 s
    assert without["e_f_N"] > 10.0 * with_do["e_f_N"]                    # 16.2 vs 0.23 N


def test_viscous_friction_below_nominal_destabilises_the_flexible_mode():
    """Spec §7: a true v ≈ 15 % below the nominal one (a·ẏ over-compensates) destabilises."""
    v = BASE.plant.motor.viscous_friction
    _, m = _run(f"plant.motor.viscous_friction={0.85 * v!r}")
    assert m["time_saturated_s"] > 3.0                                   # 7.3 s
    assert m["e_f_N"] > 5.0                                              # 17.1 N


def test_link_damping_option_changes_the_run_but_not_the_outcome(base):
    _, m = _run("plant.link.kelvin_voigt=true")
    assert m["e_f_N"] != base[1]["e_f_N"]                                # 0.209 vs 0.297 N
    assert abs(m["force_final_N"] - 20.0) < 0.3


def test_gain_bound_is_inactive_when_gains_stay_below_it(base):
    _, m = _run("controller.gain_bound=50.0")                           # K_P peaks ≈ 21
    assert m == base[1]
    _, tight = _run("controller.gain_bound=5.0")
    assert tight != base[1]


def test_no_coulomb_level_reproduces_the_papers_no_do_row():
    """The report's claim: Table III's baseline (e_p 0.652°, e_f 0.806 N) needs a Γ_c at which
    our baseline already loses the force (e_p ≥ 0.65° only from Γ_c ≈ 1.9 N·m, e_f ≈ 18 N)."""
    base = perturb(BASE, ["controller.observer=false"])
    found = []
    for gc in (1.0, 1.3, 1.6, 1.9, 2.0):
        s = perturb(base, [f"plant.friction.coulomb_torque={gc}"])
        m = scenario_metrics(s, run_scenario(s)).to_dict()
        found.append((gc, m["e_p_deg"], m["e_f_N"]))
        assert not (m["e_p_deg"] > 0.5 and m["e_f_N"] < 2.0), (gc, m)
    assert max(ep for _, ep, _ in found) > 0.65                           # 0.88° at 2.0
