"""Closed-form checks of the lumped plant and of the engine (spec §2).

Every test compares the model or a simulation with a number derived here by hand
(or by a linear-algebra routine on the paper's equations), with a stated tolerance.
Tolerances are far above what was measured (quoted in the comments) but far below
any modelling mistake, so each test can fail.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline
from scipy.linalg import expm
from scipy.optimize import brentq

from flexarm.control.pd import HoldVoltage, PDController, TickRamp
from flexarm.control.trajectory import PaperTrajectory
from flexarm.params import InitialState, SimSettings, plant_preset
from flexarm.plant.layout import P_KIND, P_USAT, PLANT_INTEGRATOR
from flexarm.plant.lumped import free_shape_angle, link_contact, plant_array
from flexarm.plant.model import rhs
from flexarm.sim.engine import simulate

METHODS = ("compiled", "python", "checking")


def _paper(**environment):
    base = plant_preset("paper")
    return base.replace(environment=dict(base.environment.model_dump(), **environment))


def _held_motor(plant, **environment):
    """The same plant with a stiction level no torque can overcome (motor stays stuck)."""
    env = dict(plant.environment.model_dump(), **environment)
    return plant.replace(friction={"coulomb_torque": 1e9, "law": "karnopp"}, environment=env)


# --------------------------------------------------------------------------- free motion
def _zero_crossings(t, y, dy):
    """Zero crossings of a sampled signal, by cubic Hermite interpolation (uses the rate)."""
    idx = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
    out = []
    for i in idx:
        spline = CubicHermiteSpline(t[i:i + 2], y[i:i + 2], dy[i:i + 2])
        out.append(brentq(spline, t[i], t[i + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps))
    return np.array(out)


@pytest.mark.parametrize("substeps", [None, 1, 2])
def test_free_tip_oscillation_period_and_amplitude(substeps):
    """Motor stuck, u = 0, tip deflected: m l² θ̈t = −c θt, so θt = A cos(ω t), ω = √(c/(m l²))."""
    plant = _held_motor(plant_preset("paper"), surface_angle=1.0)  # surface far away
    m, l, c = plant.link.tip_mass, plant.link.length, plant.link.stiffness
    omega = math.sqrt(c / (m * l * l))
    period = 2 * math.pi / omega  # 0.8126 s
    a0 = 0.05
    res = simulate(plant, HoldVoltage(voltage=0.0), SimSettings(duration=10.0, substeps=substeps),
                   initial=InitialState(tip_angle=a0)).raise_for_status()
    t, th, dth = res["time"], res["tip_angle"], res["tip_rate"]

    # the motor really is held, the arm never reaches the surface
    assert res.events == ()
    assert np.all(res["motor_angle"] == 0.0) and np.all(res["motor_rate"] == 0.0)
    assert np.all(res["slip"] == 0) and np.all(res["contact"] == 0)

    zc = _zero_crossings(t, th, dth)
    assert len(zc) == 25  # 12 full periods
    measured = 2 * (zc[-1] - zc[0]) / (len(zc) - 1)
    rel = measured / period - 1
    # measured: +1.9e-12 (2 sub-steps), +3.0e-11 (1 sub-step)
    assert abs(rel) < 1e-6

    # amplitude from the invariant A² = θt² + (θ̇t/ω)²
    amp = np.sqrt(th**2 + (dth / omega) ** 2)
    drift = amp[-1] / a0 - 1
    # measured: −4.7e-13 (2 sub-steps), −1.5e-11 (1 sub-step); bound stated 1e-9
    assert abs(drift) < 1e-9
    assert amp.max() <= a0 * (1 + 1e-14)  # RK4 never pumps energy into an oscillator

    # and both match classical RK4 on a harmonic oscillator with h = T/nsub, θ = ωh:
    # period error (θ⁴/120), amplitude factor |R(iθ)| = 1 − θ⁶/144 + O(θ⁸) per step
    h = res.settings.sample_time / res.substeps
    theta = omega * h
    n_steps = res.substeps * (len(t) - 1)
    assert rel == pytest.approx(theta**4 / 120, rel=0.05, abs=2e-13)
    assert drift == pytest.approx(-n_steps * theta**6 / 144, rel=0.05, abs=5e-14)
    assert np.max(np.abs(th - a0 * np.cos(omega * t))) < 1e-9  # measured 7e-12 (2 sub-steps)


# --------------------------------------------------------------------------- static contact
def _contact_residual(plant, thm, z):
    """(θ̈t, θ̇c) of eq. (12) at rest (all rates 0) for z = (θc, θt)."""
    li, en = plant.link, plant.environment
    out = link_contact(thm, 0.0, z[1], 0.0, z[0], li.tip_mass, li.length, li.stiffness, 0.0,
                       en.stiffness, en.damping, en.surface_angle, en.contact_ratio)
    return np.array(out[:2]), out[2], out[3]


@pytest.mark.parametrize("lam", [0.2, 0.5, 0.7, 0.8, 0.95, 0.99])
@pytest.mark.parametrize("push", [0.01, 0.1])
def test_static_contact_equilibrium(lam, push):
    """θ̈t = θ̇c = 0 at θc − θm = −λ² l F_e/c and θt − θm = −λ²(3 − λ) l F_e/(2c)."""
    plant = _paper(contact_ratio=lam)
    l, c = plant.link.length, plant.link.stiffness
    thm = plant.environment.surface_angle + push
    # the residual is affine in z = (θc, θt): solve it exactly as a 2×2 linear system
    f0, _, _ = _contact_residual(plant, thm, np.zeros(2))
    jac = np.column_stack([_contact_residual(plant, thm, e)[0] - f0 for e in np.eye(2)])
    z = np.linalg.solve(jac, -f0)
    z -= np.linalg.solve(jac, _contact_residual(plant, thm, z)[0])  # one refinement
    thc, tht = z
    res, fe, gl = _contact_residual(plant, thm, z)
    assert np.all(np.abs(res) < 1e-9)
    assert fe > 0
    # measured agreement ~1e-15 relative
    assert thc - thm == pytest.approx(-lam**2 * l * fe / c, rel=1e-9)
    assert tht - thm == pytest.approx(-lam**2 * (3 - lam) * l * fe / (2 * c), rel=1e-9)
    assert gl == pytest.approx(lam * l * fe, rel=1e-9)  # eq. (5) with θ̈t = 0


def _static_force(plant, thm):
    """F_e at rest in contact: F_e = k_e λl(θc − θe), θc = θm − λ² l F_e/c (solved by hand)."""
    l, c = plant.link.length, plant.link.stiffness
    ke, the, lam = (plant.environment.stiffness, plant.environment.surface_angle,
                    plant.environment.contact_ratio)
    kappa = ke * lam**3 * l * l / c
    return ke * lam * l * (thm - the) / (1 + kappa)


@pytest.mark.parametrize("lam,law", [(0.8, "bilateral"), (0.9, "bilateral"), (0.95, "bilateral"),
                                     (0.95, "unilateral")])
def test_stuck_motor_in_contact_settles_to_static_solution(lam, law):
    """Start pressed 0.05 rad into the surface with the motor stuck; after 10 s the arm rests."""
    plant = _held_motor(plant_preset("paper"), contact_ratio=lam, contact_law=law)
    l, c = plant.link.length, plant.link.stiffness
    thm = plant.environment.surface_angle + 0.05
    res = simulate(plant, HoldVoltage(voltage=0.0), SimSettings(duration=10.0),
                   initial=InitialState(motor_angle=thm, tip_angle=thm)).raise_for_status()
    assert res["contact"][0] == 1 and res["contact"][-1] == 1
    assert np.all(res["motor_angle"] == thm)
    fe = _static_force(plant, thm)
    # measured (relative): 5e-9 at λ=0.8 bilateral, ~1e-12 at λ=0.95
    assert res["contact_force"][-1] == pytest.approx(fe, rel=1e-6)
    assert res["contact_angle"][-1] - thm == pytest.approx(-lam**2 * l * fe / c, rel=1e-6)
    assert res["tip_angle"][-1] - thm == pytest.approx(-lam**2 * (3 - lam) * l * fe / (2 * c),
                                                       rel=1e-6)
    assert res["coupling_torque"][-1] == pytest.approx(lam * l * fe, rel=1e-6)


# --------------------------------------------------------------------------- shapes and M
def test_free_shape_is_the_tip_loaded_cantilever():
    """Euler–Bernoulli cantilever with a tip load: w(x) = P x²(3l − x)/(6EI)."""
    lam = np.linspace(0.05, 0.99, 20)
    l, ei, load = 0.98, 47.0, 3.0
    def w(x):
        return load * x**2 * (3 * l - x) / (6 * ei)
    slope_ratio = (w(lam * l) / (lam * l)) / (w(l) / l)  # (θc − θm)/(θt − θm)
    thm, tht = 0.3, 0.25
    got = np.array([free_shape_angle(thm, tht, x) for x in lam])
    np.testing.assert_allclose(got, thm + slope_ratio * (tht - thm), rtol=0, atol=1e-15)
    np.testing.assert_allclose(slope_ratio, lam * (3 - lam) / 2, rtol=1e-14)


def test_logged_contact_angle_in_free_motion_is_the_free_shape():
    """θc = θm + λ(3 − λ)/2 (θt − θm) at every free sample, before contact and after separation."""
    plant = plant_preset("paper", contact_ratio=0.8)
    lam = 0.8
    res = simulate(plant, PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory()),
                   SimSettings(duration=5.5)).raise_for_status()
    kinds = [e.kind for e in res.events]
    assert "contact" in kinds and "separation" in kinds and "stop" in kinds
    free = res["contact"] == 0
    t_sep = res.event_times("separation")[0]
    assert np.any(free & (res["time"] > t_sep))  # free samples after a separation are checked
    r = lam * (3 - lam) / 2
    thm, tht = res["motor_angle"][free], res["tip_angle"][free]
    dthm, dtht = res["motor_rate"][free], res["tip_rate"][free]
    np.testing.assert_allclose(res["contact_angle"][free], thm + r * (tht - thm), rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(res["contact_rate"][free], dthm + r * (dtht - dthm), rtol=0,
                               atol=1e-12)
    assert np.all(res["contact_force"][free] == 0.0)


def _eq13(m, l, c, ke, ve, the, lam, thm, tht, thc):
    """M and N of eq. (13), typed from the paper."""
    M = np.array([[m * l * lam * (3 - lam), 2 * ve * lam**3 * l],
                  [2 * m * l, (3 - lam) * ve * lam**3 * l]])
    N = np.array([2 * c / l * (thm - thc) - 2 * ke * lam**3 * l * (thc - the),
                  2 * c / l * (thm - tht) - (3 - lam) * ke * lam**3 * l * (thc - the)])
    return M, N


@pytest.mark.parametrize("lam", [0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.99])
@pytest.mark.parametrize("m,l,ve", [(2.504, 0.98, 57.3), (0.0437, 0.98, 1.0), (1.0, 0.5, 3.0)])
def test_det_M_closed_form(lam, m, l, ve):
    M, _ = _eq13(m, l, 1.0, 1.0, ve, 0.0, lam, 0.0, 0.0, 0.0)
    expected = m * l * l * ve * lam**3 * (lam - 1) ** 2 * (lam - 4)
    assert np.linalg.det(M) == pytest.approx(expected, rel=1e-12)
    assert expected < 0


def test_link_contact_solves_eq13_and_satisfies_eqs_4_5_9_11():
    rng = np.random.default_rng(20240613)
    base = plant_preset("paper")
    m, l, c = base.link.tip_mass, base.link.length, base.link.stiffness
    ke, ve = base.environment.stiffness, base.environment.damping
    for _ in range(200):
        lam = rng.uniform(0.05, 0.99)
        the = rng.uniform(-0.5, 0.5)
        thm, dthm, tht, dtht, thc = rng.normal(size=5) * [0.5, 1.0, 0.5, 1.0, 0.5]
        ddtht, dthc, fe, gl = link_contact(thm, dthm, tht, dtht, thc, m, l, c, 0.0, ke, ve,
                                           the, lam)
        M, N = _eq13(m, l, c, ke, ve, the, lam, thm, tht, thc)
        x = np.linalg.solve(M, N)
        scale = np.abs(np.linalg.solve(np.abs(M), np.abs(N))).max() + np.abs(x).max()
        assert abs(ddtht - x[0]) <= 1e-10 * scale
        assert abs(dthc - x[1]) <= 1e-10 * scale
        assert fe == pytest.approx(ke * lam * l * (thc - the) + ve * lam * l * dthc, rel=1e-12,
                                   abs=1e-9)  # eq. (4)
        assert gl == pytest.approx(m * l * l * ddtht + lam * l * fe, rel=1e-12, abs=1e-9)  # (5)
        fn = -fe
        big = 2 * c / l * (abs(thc - thm) + abs(tht - thm)) + m * l * abs(ddtht) + abs(fe)
        # eq. (9) and eq. (11) with F_n = −F_e
        assert abs(2 * c / l * (thc - thm) - (m * l * lam * (lam - 3) * ddtht
                                              + 2 * lam**2 * fn)) <= 1e-11 * big
        assert abs(2 * c / l * (tht - thm) - (-2 * m * l * ddtht
                                              + lam**2 * (3 - lam) * fn)) <= 1e-11 * big


def test_link_contact_with_kelvin_voigt_damping():
    """Eqs. (9) and (11) with every beam deflection δ replaced by δ + τ δ̇ (spec §2 option)."""
    rng = np.random.default_rng(7)
    base = plant_preset("paper")
    m, l, c = base.link.tip_mass, base.link.length, base.link.stiffness
    ke, ve = base.environment.stiffness, base.environment.damping
    for _ in range(100):
        lam = rng.uniform(0.05, 0.99)
        tau = rng.uniform(0.0, 0.05)
        the = rng.uniform(-0.5, 0.5)
        thm, dthm, tht, dtht, thc = rng.normal(size=5) * [0.5, 1.0, 0.5, 1.0, 0.5]
        ddtht, dthc, fe, gl = link_contact(thm, dthm, tht, dtht, thc, m, l, c, tau, ke, ve,
                                           the, lam)
        fn = -fe
        assert fe == pytest.approx(ke * lam * l * (thc - the) + ve * lam * l * dthc, rel=1e-12,
                                   abs=1e-9)
        d1 = (thc - thm) + tau * (dthc - dthm)
        d2 = (tht - thm) + tau * (dtht - dthm)
        big = 2 * c / l * (abs(d1) + abs(d2)) + m * l * abs(ddtht) + abs(fe) + 1e-300
        assert abs(2 * c / l * d1 - (m * l * lam * (lam - 3) * ddtht + 2 * lam**2 * fn)) \
            <= 1e-11 * big
        assert abs(2 * c / l * d2 - (-2 * m * l * ddtht + lam**2 * (3 - lam) * fn)) \
            <= 1e-11 * big


@pytest.mark.parametrize("lam,kv", [(0.3, False), (0.8, False), (0.8, True), (0.97, True)])
def test_rhs_in_contact_uses_eq13(lam, kv):
    """The kernel's right-hand side (hot path, cached M⁻¹) equals link_contact's solve."""
    base = plant_preset("paper", contact_ratio=lam)
    plant = base.replace(link=dict(base.link.model_dump(), kelvin_voigt=kv))
    p = plant_array(plant)
    li, en = plant.link, plant.environment
    rng = np.random.default_rng(3)
    dx = np.zeros(6)
    for _ in range(50):
        x = rng.normal(size=6) * 0.3
        x[5] = x[4] - en.surface_angle
        rhs(x, np.array([1, 1], dtype=np.int64), 0.0, p, dx)
        ddtht, dthc, _, _ = link_contact(x[0], x[1], x[2], x[3], x[4], li.tip_mass, li.length,
                                         li.stiffness, li.damping_time, en.stiffness,
                                         en.damping, en.surface_angle, lam)
        assert dx[3] == pytest.approx(ddtht, rel=1e-12, abs=1e-12 * abs(ddtht) + 1e-12)
        assert dx[4] == pytest.approx(dthc, rel=1e-12, abs=1e-12)
        assert dx[5] == dx[4]


# --------------------------------------------------------------------------- contact time
def _free_slip_solution(plant, voltage):
    """Exact free motion from rest with the motor slipping forwards (Γ_F = +Γ_c constant).

    z = (θm, θ̇m, θt, θ̇t, 1), ż = A z: J n² θ̈m = K n u − v n² θ̇m − Γ_c − c(θm − θt),
    m l² θ̈t = c(θm − θt).
    """
    mo, li = plant.motor, plant.link
    jn = mo.inertia * mo.gear_ratio**2
    vn = mo.viscous_friction * mo.gear_ratio**2
    c, ml2 = li.stiffness, li.tip_mass * li.length**2
    drive = mo.torque_constant * mo.gear_ratio * voltage - plant.friction.coulomb_torque
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1, 0], A[1, 1], A[1, 2], A[1, 4] = -c / jn, -vn / jn, c / jn, drive / jn
    A[2, 3] = 1.0
    A[3, 0], A[3, 2] = c / ml2, -c / ml2
    z0 = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
    return lambda t: (expm(A * t) @ z0)[:4]


@pytest.fixture(scope="module")
def approach():
    voltage = 5.0
    plant = _paper(surface_angle=0.2)
    lam = plant.environment.contact_ratio
    state = _free_slip_solution(plant, voltage)

    def gap(t):
        thm, _, tht, _ = state(t)
        return thm + lam * (3 - lam) / 2 * (tht - thm) - plant.environment.surface_angle

    grid = np.linspace(0.0, 1.0, 1001)
    g = np.array([gap(t) for t in grid])
    i = int(np.argmax(g >= 0.0))
    assert i > 0
    # the closed form is valid only while the motor keeps slipping forwards
    assert min(state(t)[1] for t in grid[1:i + 1]) > 0.0
    t_contact = brentq(gap, grid[i - 1], grid[i], xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return plant, voltage, state, t_contact  # t_contact ≈ 0.59718 s


@pytest.mark.parametrize("method", METHODS)
def test_first_contact_time_matches_closed_form(approach, method):
    plant, voltage, state, t_contact = approach
    res = simulate(plant, HoldVoltage(voltage=voltage), SimSettings(duration=0.65),
                   method=method).raise_for_status()
    assert res.events[0].kind == "breakaway" and res.events[0].time == 0.0
    assert res.events[1].kind == "contact"
    # measured: 2.0e-13 s (compiled, python), 3e-16 s (checking)
    assert abs(res.contact_time - t_contact) < 1e-6
    assert res.contact_time == pytest.approx(t_contact, abs=1e-9)
    k = 500
    exact = state(res["time"][k])
    got = np.array([res[n][k] for n in ("motor_angle", "motor_rate", "tip_angle", "tip_rate")])
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-9 * np.abs(exact).max())


# --------------------------------------------------------------------------- ZOH convention
@pytest.mark.parametrize("method", METHODS)
def test_zero_order_hold_convention(method):
    """Integrator plant ẋ = u, u_k = k held on [t_k, t_k+1): x(t_k) = T Σ_{j<k} j = T k(k−1)/2."""
    plant = plant_preset("paper")
    p = plant_array(plant)
    p[P_KIND] = PLANT_INTEGRATOR
    p[P_USAT] = 1e12
    T = 0.01
    res = simulate(plant, TickRamp(slope=1.0), SimSettings(duration=1.0, sample_time=T),
                   method=method, plant_vector=p).raise_for_status()
    k = np.arange(101)
    assert len(res["time"]) == 101
    np.testing.assert_array_equal(res["time"], k * T)  # t_k = k·T, never accumulated
    np.testing.assert_array_equal(res["command_voltage"], k.astype(float))
    exact = T * k * (k - 1) / 2
    # measured: 7e-15 (compiled, python) and 4e-14 (checking) absolute on x ≤ 49.5
    np.testing.assert_allclose(res["motor_angle"], exact, rtol=1e-12, atol=1e-12)
