"""Blocks II–IV against hand-computed values (spec §3–§5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.control import apidsmc as A
from flexarm.control.apidsmc import APIDSMC
from flexarm.control.impedance import impedance_advance, target_stiffness
from flexarm.control.trajectory import ConstantTrajectory
from flexarm.errors import ParameterError
from flexarm.estimation.fictitious_arm import F_DTHT, F_THT, update_contact_ratio
from flexarm.params import DEG_PER_RAD, SimSettings, plant_preset
from flexarm.plant.layout import NY, Y_DTHM, Y_GL, Y_THM
from flexarm.plant.lumped import link_contact

PLANT = plant_preset("paper", contact_ratio=0.8)
SETTINGS = SimSettings(duration=1.0)


def test_target_stiffness_eq23_paper_numbers():
    # per degree: k_e λ l = 100·0.8·0.98 = 78.4 N/deg; (78.4·5 − 20) = 372 → k_p = 1568/372 N/deg
    kp = target_stiffness(20.0, PLANT.environment.stiffness, 0.8, 0.98, math.radians(30.0),
                          math.radians(25.0))
    assert kp == pytest.approx(20.0 * 78.4 / 372.0 * DEG_PER_RAD, rel=1e-12)


def test_target_stiffness_without_solution_is_rejected():
    with pytest.raises(ParameterError, match="desired_force"):
        APIDSMC(nominal=PLANT, desired_force=2000.0)


def test_impedance_filter_steady_state_is_force_over_kp():
    kp, force = 241.5, 20.0
    eps, deps = 0.0, 0.0
    for _ in range(4000):  # 4 s at T = 1 ms; slowest pole −3.3 s⁻¹
        eps, deps = impedance_advance(eps, deps, force, kp, 1 / 3, 1 / 100, 1e-3, 1)
    assert eps == pytest.approx(force / kp, rel=1e-5)
    assert abs(deps) < 1e-5 * force / kp


def test_impedance_filter_matches_matrix_exponential():
    from scipy.linalg import expm

    kp, force, T = 241.5, 20.0, 1e-3
    a = np.array([[0.0, 1.0], [-100.0, -100.0 / 3.0]])  # k_p/k_m, k_d/k_m
    bvec = np.array([0.0, force / (kp / 100.0)])
    aug = np.zeros((3, 3))
    aug[:2, :2] = a * T
    aug[:2, 2] = bvec * T
    phi = expm(aug)
    state = np.array([1e-3, -2e-3])
    expect = phi[:2, :2] @ state + phi[:2, 2]
    got = impedance_advance(state[0], state[1], force, kp, 1 / 3, 1 / 100, T, 1)
    # one RK4 step, h·|fastest pole| = 0.03: local error ~1e-8 relative
    np.testing.assert_allclose(got, expect, rtol=3e-8)


def test_contact_ratio_update_moves_towards_quasi_static_truth():
    # static contact, same motor angle: the coupling torque falls as λ grows,
    # so an estimate below the truth sees Γ_l^f > Γ_l and eq. (24) raises it.
    p = PLANT.link
    e = PLANT.environment

    def static_torque(lam):
        thm = math.radians(30.0)

        def res(z):
            dd, dc, fe, gl = link_contact(thm, 0.0, z[0], 0.0, z[1], p.tip_mass, p.length,
                                          p.stiffness, 0.0, e.stiffness, e.damping,
                                          e.surface_angle, lam)
            return np.array([dd, dc])

        # (θ̈t, θ̇c) is affine in (θt, θc): one linear solve gives the equilibrium
        r0 = res(np.zeros(2))
        jac = np.column_stack([res(np.eye(2)[i]) - r0 for i in range(2)])
        tht, thc = np.linalg.solve(jac, -r0)
        return link_contact(thm, 0.0, tht, 0.0, thc, p.tip_mass, p.length, p.stiffness, 0.0,
                            e.stiffness, e.damping, e.surface_angle, lam)[3]

    g_true, g_low, g_high = static_torque(0.8), static_torque(0.6), static_torque(0.9)
    assert g_low > g_true > g_high
    assert update_contact_ratio(0.6, 2e-4, g_low, g_true, 0.2, 0.95) > 0.6
    assert update_contact_ratio(0.9, 2e-4, g_high, g_true, 0.2, 0.95) < 0.9
    assert update_contact_ratio(0.9, 1.0, 100.0, 0.0, 0.2, 0.95) == 0.95  # clipped


def _hand_step(ctrl, cs, y, t):
    """Spec §4–§5 written out independently for a free fictitious arm at k = 0."""
    n = PLANT.motor.gear_ratio
    J, v, K = PLANT.motor.inertia, PLANT.motor.viscous_friction, PLANT.motor.torque_constant
    m, l = PLANT.link.tip_mass, PLANT.link.length
    inertia = J * n * n + m * l * l
    a, b, z = -v * n * n / inertia, K * n / inertia, 0.0  # F̂e = 0 in free motion
    thd, dthd, ddthd = math.radians(10 * t - 5), math.radians(10.0), 0.0  # eq. (56), 1 < t < 3
    lam = cs[A.S_LAM]
    kp = target_stiffness(ctrl.desired_force, PLANT.environment.stiffness, lam, l,
                          ctrl.impedance_angle, PLANT.environment.surface_angle)
    eps, deps = cs[A.S_EPS], cs[A.S_DEPS]
    ddeps = (0.0 - kp / 3 * deps - kp * eps) / (kp / 100)
    thr, dthr, ddthr = thd - eps, dthd - deps, ddthd - ddeps
    yv, dy = cs[A.S_F + F_THT], cs[A.S_F + F_DTHT]
    e, de, E = thr - yv, dthr - dy, cs[A.S_E]
    dther = dthr + ctrl.k1 * e + ctrl.k0 * E
    sigma = dy - dther
    ddther = ddthr + ctrl.k1 * de + ctrl.k0 * e
    u_pid = (cs[A.S_KP] * e + cs[A.S_KI] * E + cs[A.S_KD] * de) / b
    sat = max(-1.0, min(1.0, sigma / ctrl.boundary_layer))
    u_s = -(a * dy + z - ddther + ctrl.k_s * sigma + ctrl.k_st * sat) / b
    e_hat = cs[A.S_DHAT] + ctrl.observer_gain * sigma
    u_n = -e_hat / b
    u = u_pid + u_s + u_n
    ua = max(-10.0, min(10.0, u))
    d_next = cs[A.S_DHAT] + 1e-3 * (-ctrl.observer_gain * (a * dy + b * ua + z - ddther + e_hat))
    kp_next = cs[A.S_KP] - 1e-3 * ctrl.eta1 * sigma * e
    return u, sigma, e_hat, d_next, kp_next


@pytest.mark.parametrize("observer", [True, False])
def test_one_controller_step_from_a_known_state(observer):
    ctrl = APIDSMC(nominal=PLANT, observer=observer)
    stepper = ctrl.stepper(PLANT, SETTINGS)
    cs = stepper.cs
    cs[A.S_STARTED] = 1.0
    cs[A.S_E], cs[A.S_KP], cs[A.S_KI], cs[A.S_KD] = 0.01, 2.0, 1.5, 0.5
    cs[A.S_DHAT], cs[A.S_EPS], cs[A.S_DEPS], cs[A.S_LAM] = 0.3, 1e-3, 2e-3, 0.8
    cs[A.S_F + F_THT], cs[A.S_F + F_DTHT] = 0.2, 0.5
    y = np.zeros(NY)
    y[Y_THM], y[Y_DTHM], y[Y_GL] = 0.21, 0.4, 1.0
    cs[A.S_THM_PREV] = y[Y_THM]
    before = cs.copy()
    u = stepper.step(0, 1.5, y)
    u_ref, sigma, e_hat, d_next, kp_next = _hand_step(ctrl, before, y, 1.5)
    if not observer:
        u_ref += e_hat / (PLANT.motor.torque_constant * 50 / (
            PLANT.motor.inertia * 2500 + PLANT.link.tip_mass * 0.98**2))
        d_next = before[A.S_DHAT]
    assert u == pytest.approx(u_ref, rel=1e-12)
    internals = dict(zip(A.INTERNAL_NAMES, stepper.internals, strict=False))
    assert internals["sigma"] == pytest.approx(sigma, rel=1e-12)
    assert cs[A.S_DHAT] == pytest.approx(d_next, rel=1e-12)
    assert cs[A.S_KP] == pytest.approx(kp_next, rel=1e-12)


def test_observer_reduced_dynamics_track_a_constant_disturbance():
    """On the nominal 2nd-order model ÿ = aẏ + bu + d, ê → d at rate ∂p/∂σ (eq. 46)."""
    ctrl = APIDSMC(nominal=PLANT, controlled_angle="motor",
                   trajectory=ConstantTrajectory(angle=0.0))
    stepper = ctrl.stepper(PLANT, SETTINGS)
    n = PLANT.motor.gear_ratio
    inertia = PLANT.motor.inertia * n * n + PLANT.link.tip_mass * PLANT.link.length**2
    a = -PLANT.motor.viscous_friction * n * n / inertia
    b = PLANT.motor.torque_constant * n / inertia
    d = 0.7  # rad/s², within what ±10 V can cancel
    T, sub = 1e-3, 50
    yv = np.zeros(NY)
    pos, vel = 0.0, 0.0
    e_hat, times = [], []
    for k in range(3000):
        yv[Y_THM], yv[Y_DTHM] = pos, vel
        u = stepper.step(k, k * T, yv.copy())
        assert abs(u) < 10.0  # unsaturated, so eq. (46) holds
        e_hat.append(stepper.internals[A.INTERNAL_NAMES.index("e_hat")])
        times.append(k * T)
        h = T / sub
        for _ in range(sub):  # exact enough: h|a| ≈ 2.4e-4
            acc = a * vel + b * u + d
            pos += h * vel + 0.5 * h * h * acc
            vel += h * acc
    e_hat = np.array(e_hat)
    times = np.array(times)
    assert e_hat[-1] == pytest.approx(d, rel=1e-3)
    # the estimation error decays like exp(−(∂p/∂σ) t): compare the rate over 0.2–1.2 s
    err = np.abs(d - e_hat)
    i0, i1 = np.searchsorted(times, [0.2, 1.2])
    rate = -math.log(err[i1] / err[i0]) / (times[i1] - times[i0])
    assert rate == pytest.approx(ctrl.observer_gain, rel=0.1)


def test_beam_nominal_is_refused_with_a_clear_error():
    """Regression: a beam nominal (λ = 1) was accepted and died in a ZeroDivisionError."""
    from flexarm.params import plant_preset

    beam = plant_preset("paper", contact_ratio=1.0, link_model="beam")
    with pytest.raises(ParameterError, match=r"nominal\.link_model = 'beam'"):
        APIDSMC(nominal=beam)


def test_fictitious_arm_substeps_follow_the_links_own_rate():
    """The tip's ω = √(c/(m l²)) of eq. (14) counts, not only the contact's rate: a
    light tip (1e-4 kg) needs ω·T/0.25 = 5 sub-steps, not the contact's 1 at λ̂ = 0.5."""
    from flexarm.estimation.fictitious_arm import (FICT_STEP_STIFFNESS, fict_matrix_inverse,
                                                   fict_substeps, link_rate)
    from flexarm.plant.lumped import plant_array

    light = plant_preset("paper")
    light = light.model_copy(update={"link": light.link.model_copy(update={"tip_mass": 1e-4})})
    pn = plant_array(light)
    c, m, length = light.link.stiffness, 1e-4, light.link.length
    omega = math.sqrt(c / (m * length**2))
    assert link_rate(pn) == pytest.approx(omega, rel=1e-12)  # τ = 0: ω itself
    T = 1e-3
    n = fict_substeps(pn, 0.5, T, fict_matrix_inverse(pn, 0.5))
    assert n == math.ceil(T * omega / FICT_STEP_STIFFNESS) == 5
    # the paper's arm (ω = 7.7 1/s) keeps the contact's count: 2 sub-steps at λ̂ = 0.8
    pp = plant_array(plant_preset("paper"))
    assert fict_substeps(pp, 0.8, T, fict_matrix_inverse(pp, 0.8)) == 2


def test_a_nominal_too_stiff_for_the_fictitious_arm_is_refused_with_its_range():
    plant = plant_preset("paper")
    light = plant.model_copy(update={"link": plant.link.model_copy(update={"tip_mass": 1e-9})})
    ctrl = APIDSMC.for_plant(light)
    with pytest.raises(ParameterError, match=r"tip_mass = 1e-09 kg.*tip_mass ≳ 5\.8\de-09 kg"):
        ctrl.parameter_vector(light, SimSettings())
    ok = plant.model_copy(update={"link": plant.link.model_copy(update={"tip_mass": 6e-9})})
    APIDSMC.for_plant(ok).parameter_vector(ok, SimSettings())  # just inside: accepted
