"""The baseline controllers: single steps against hand-computed values, the registry, and a
full paper-08 run of each that makes contact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.control.apidsmc import APIDSMC
from flexarm.control.apidsmc_variants import APIDSMCFixed, APIDSMCNoDO
from flexarm.control.explicit_force import ExplicitForce
from flexarm.control.registry import controller_class
from flexarm.control.rigid_impedance import RigidImpedance
from flexarm.errors import ParameterError
from flexarm.io.scenario import load_scenario
from flexarm.params import SimSettings
from flexarm.plant.layout import NY, Y_DTHM, Y_FE, Y_THM
from flexarm.sim.engine import simulate

T = 1e-3
SETTINGS = SimSettings(sample_time=T, duration=1.0)
D2R = math.pi / 180


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper-08")


def measurement(thm=0.0, dthm=0.0, fe=0.0):
    y = np.zeros(NY)
    y[Y_THM], y[Y_DTHM], y[Y_FE] = thm, dthm, fe
    return y


def step(controller, plant, k, t, y, cs=None):
    cp = controller.parameter_vector(plant, SETTINGS)
    cs = controller.initial_state(plant, SETTINGS) if cs is None else cs
    out = np.zeros(max(1, len(controller.internals)))
    u = type(controller).step_function(k, t, y, cp, cs, out)
    return u, cs, out


# ------------------------------------------------------------------ rigid impedance
def test_rigid_impedance_stiffness_is_eq23_at_the_tip(scenario):
    c = RigidImpedance.for_plant(scenario.nominal)
    ke, l = 5729.5779513082325, 0.98
    the, thd, F = 25 * D2R, 30 * D2R, 20.0
    assert c.stiffness() == pytest.approx(F * ke * l / (ke * l * (thd - the) - F), rel=1e-12)


def test_rigid_impedance_step_by_hand(scenario):
    """t = 0.5 s: θd = 5t² deg, θ̇d = 10t deg/s, θ̈d = 10 deg/s²; ε = 0.01, ε̇ = 0.02."""
    c = RigidImpedance.for_plant(scenario.nominal, bandwidth=10.0, damping=0.7)
    p = scenario.nominal
    J, v, n, K = (p.motor.inertia, p.motor.viscous_friction, p.motor.gear_ratio,
                  p.motor.torque_constant)
    l, m = p.link.length, p.link.tip_mass
    kp = c.stiffness()
    eps, deps, F, thm, dthm = 0.01, 0.02, 3.0, 0.02, 0.1
    cs = np.array([eps, deps])
    u, cs, out = step(c, p, 500, 0.5, measurement(thm, dthm, F), cs)
    ddeps = (F - kp / 3 * deps - kp * eps) / (kp / 100)       # eq. (20)
    thr = 1.25 * D2R - eps
    dthr = 5.0 * D2R - deps
    ddthr = 10.0 * D2R - ddeps
    I = J * n * n + m * l * l
    expect = (I * (ddthr + 2 * 0.7 * 10 * (dthr - dthm) + 100 * (thr - thm))
              + v * n * n * dthm + l * F) / (K * n)
    assert u == pytest.approx(expect, rel=1e-12)
    assert out[:5] == pytest.approx([1.25 * D2R, thr, eps, thr - thm, F], rel=1e-12)
    # ε advanced one sample of the impedance filter with F held (≈ Euler for small T)
    assert cs[0] == pytest.approx(eps + T * deps, rel=1e-3)
    assert cs[1] == pytest.approx(deps + T * ddeps, rel=1e-2)


def test_rigid_impedance_rejects_a_stiffness_without_solution(scenario):
    with pytest.raises(ParameterError, match="desired_force"):
        RigidImpedance.for_plant(scenario.nominal, desired_force=1000.0)


# ------------------------------------------------------------------ explicit force
def test_explicit_force_free_motion_is_pd(scenario):
    c = ExplicitForce(kp=100.0, kd=10.0)
    u, cs, out = step(c, scenario.plant, 500, 0.5, measurement(0.02, 0.1, 0.0))
    expect = 100.0 * (1.25 * D2R - 0.02) + 10.0 * (5.0 * D2R - 0.1)
    assert u == pytest.approx(expect, rel=1e-12)
    assert cs[0] == 0.0 and cs[2] == pytest.approx(expect, rel=1e-12)
    assert out[1] == 0.0


def test_explicit_force_switches_bumplessly_and_integrates(scenario):
    c = ExplicitForce(kp=100.0, kd=10.0, kf=0.1, ki=2.0, kv=3.0, desired_force=20.0)
    cs = np.array([0.0, 0.0, 1.5])  # free; last free-motion command 1.5 V
    u, cs, out = step(c, scenario.plant, 3000, 3.0, measurement(0.4, 0.2, 4.0), cs)
    assert u == pytest.approx(1.5 + 0.1 * 16.0 - 3.0 * 0.2, rel=1e-12)
    assert cs[0] == 1.0
    assert cs[1] == pytest.approx(1.5 + T * 2.0 * 16.0, rel=1e-12)
    # latched: a later sample with no force stays in the force loop
    u, cs, out = step(c, scenario.plant, 3001, 3.001, measurement(0.4, 0.0, 0.0), cs)
    assert u == pytest.approx(1.5 + T * 32.0 + 0.1 * 20.0, rel=1e-12)
    assert out[1] == 1.0


def test_explicit_force_integral_is_clipped(scenario):
    c = ExplicitForce(ki=1e6, integral_limit=4.0)
    cs = np.array([1.0, 0.0, 0.0])
    step(c, scenario.plant, 0, 0.0, measurement(fe=1.0), cs)
    assert cs[1] == 4.0


# ------------------------------------------------------------------ APIDSMC variants
def test_apidsmc_fixed_is_the_paper_controller_with_eta_zero(scenario):
    fixed = APIDSMCFixed.for_plant(scenario.nominal)
    ref = APIDSMC.for_plant(scenario.nominal, eta1=0.0, eta2=0.0, eta3=0.0)
    assert type(fixed).step_function is APIDSMC.step_function
    np.testing.assert_array_equal(fixed.parameter_vector(scenario.plant, SETTINGS),
                                  ref.parameter_vector(scenario.plant, SETTINGS))
    assert scenario.controller.eta1 > 0  # the paper's adapts
    with pytest.raises(ParameterError, match="eta2"):
        APIDSMCFixed.for_plant(scenario.nominal, eta2=1.0)


def test_apidsmc_no_do_has_the_observer_off(scenario):
    c = APIDSMCNoDO.for_plant(scenario.nominal)
    assert c.observer is False
    with pytest.raises(ParameterError, match="observer"):
        APIDSMCNoDO.for_plant(scenario.nominal, observer=True)


# ------------------------------------------------------------------ registry, full runs
NAMES = ("apidsmc-fixed", "apidsmc-no-do", "rigid-impedance", "explicit-force")


def test_registered_by_name():
    assert controller_class("rigid-impedance") is RigidImpedance
    assert controller_class("explicit-force") is ExplicitForce
    assert controller_class("apidsmc-fixed") is APIDSMCFixed
    assert controller_class("apidsmc-no-do") is APIDSMCNoDO


@pytest.mark.parametrize("name", NAMES)
def test_runs_paper_08_with_contact(scenario, name):
    c = controller_class(name).for_plant(scenario.nominal,
                                         desired_force=scenario.controller.desired_force)
    r = simulate(scenario.plant, c, scenario.sim)
    assert r.status == "completed", r.message
    assert any(e.kind == "contact" for e in r.events)
    assert np.all(np.isfinite(r["applied_voltage"]))
    assert r["contact_force"][-1] > 1.0  # pressing at the end
