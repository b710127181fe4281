"""Linear models of the lumped link: finite differences of rhs, closed forms, nonlinear runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.analysis.linear import (
    characteristic_polynomial,
    contact_equilibrium,
    eigen_relative_error,
    free_link_frequency,
    linear_matrices,
    state_names,
)
from flexarm.errors import ParameterError
from flexarm.params import InitialState, plant_preset
from flexarm.plant.layout import NX, NY, X_DTHM, X_DTHT, X_S, X_THC, X_THM, X_THT, Y_FE, Y_GL
from flexarm.plant.model import outputs, plant_vector, rhs

SLOTS = {"theta_m": X_THM, "dtheta_m": X_DTHM, "theta_t": X_THT, "dtheta_t": X_DTHT,
         "theta_c": X_THC}


def _plant(lam=0.8, mass_scale=1.0, kelvin_voigt=False, coulomb=None):
    p = plant_preset("paper", contact_ratio=lam)
    link = p.link.replace(tip_mass=p.link.tip_mass * mass_scale, kelvin_voigt=kelvin_voigt)
    p = p.replace(link=link)
    if coulomb is not None:
        p = p.replace(friction=p.friction.replace(coulomb_torque=coulomb))
    return p


def _full_state(names, values, the):
    x = np.zeros(NX)
    for n, v in zip(names, values, strict=True):
        x[SLOTS[n]] = v
    x[X_S] = x[X_THC] - the
    return x


def _fd(plant, contact, motor, x0, u0=0.7):
    """Central differences of flexarm.plant.model.rhs on the model's states and input."""
    p = plant_vector(plant)
    mode = np.array([int(contact), 1 if motor == "slip" else 0], dtype=np.int64)
    names = state_names(contact, motor)
    rows = [SLOTS[n] for n in names]

    def f(x, u):
        dx = np.zeros(NX)
        rhs(x, mode, u, p, dx)
        return dx[rows]

    cols = rows if motor == "slip" else [X_THM, *rows]
    J = np.zeros((len(rows), len(cols) + 1))
    for j, slot in enumerate(cols):
        h = 1e-6
        xp, xm = x0.copy(), x0.copy()
        xp[slot] += h
        xm[slot] -= h
        J[:, j] = (f(xp, u0) - f(xm, u0)) / (2 * h)
    J[:, -1] = (f(x0, u0 + 1e-4) - f(x0, u0 - 1e-4)) / 2e-4
    if motor == "slip":
        return J[:, :-1], J[:, -1:]
    return J[:, 1:-1], J[:, :1]  # held: θm is the input, u does nothing


STATE = {"theta_m": 0.5, "dtheta_m": 0.3, "theta_t": 0.47, "dtheta_t": -0.2, "theta_c": 0.46}


@pytest.mark.parametrize("lam", [0.3, 0.8])
@pytest.mark.parametrize("contact", [False, True])
@pytest.mark.parametrize("motor", ["slip", "held"])
@pytest.mark.parametrize("kv", [False, True])
def test_matrices_match_finite_differences_of_rhs(lam, contact, motor, kv):
    plant = _plant(lam, kelvin_voigt=kv)
    names = state_names(contact, motor)
    x0 = _full_state(list(STATE), list(STATE.values()), plant.environment.surface_angle)
    A, B, C, D = linear_matrices(plant, contact, motor)
    A_fd, B_fd = _fd(plant, contact, motor, x0)
    scale = np.max(np.abs(A))
    np.testing.assert_allclose(A, A_fd, rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(B[:, :1], B_fd, rtol=0, atol=1e-7 * np.max(np.abs(B)))
    assert A.shape == (len(names), len(names))
    if motor == "slip":  # the friction input: −1/(J n²) on θ̈m, as Γ_c·slip in eq. (18)
        jn2 = plant.motor.inertia * plant.motor.gear_ratio**2
        assert B[1, 1] == pytest.approx(-1.0 / jn2)


@pytest.mark.parametrize("contact", [False, True])
def test_outputs_match_plant_outputs(contact):
    """F_e and Γ_l rows of C (and D for the held motor) against flexarm.plant.model.outputs."""
    plant = _plant(0.7)
    p = plant_vector(plant)
    mode = np.array([int(contact), 1], dtype=np.int64)
    the = plant.environment.surface_angle
    x0 = _full_state(list(STATE), list(STATE.values()), the)
    dx = np.array([0.01, -0.02, 0.015, 0.03, -0.005])
    x1 = _full_state(list(STATE), np.array(list(STATE.values())) + dx, the)
    y0, y1 = np.zeros(NY), np.zeros(NY)
    outputs(x0, mode, p, y0)
    outputs(x1, mode, p, y1)
    A, B, C, D = linear_matrices(plant, contact, "slip")
    dxs = dx[:A.shape[0]]
    assert C[3] @ dxs == pytest.approx(y1[Y_FE] - y0[Y_FE], rel=1e-9, abs=1e-12)
    assert C[4] @ dxs == pytest.approx(y1[Y_GL] - y0[Y_GL], rel=1e-9)
    if not contact:  # θc output is the static shape; its rate is rhs's θ̇c
        d = np.zeros(NX)
        rhs(x0, mode, 0.3, p, d)
        x4 = np.array([x0[X_THM], x0[X_DTHM], x0[X_THT], x0[X_DTHT]])
        assert C[2] @ (A @ x4 + B[:, 0] * 0.3) == pytest.approx(d[X_THC], rel=1e-12)


LAMS = (0.2, 0.4, 0.6, 0.7, 0.8, 0.9, 0.95)
MASSES = (0.25, 1.0, 4.0)


@pytest.mark.parametrize("contact", [False, True])
@pytest.mark.parametrize("motor", ["slip", "held"])
def test_eigenvalues_against_characteristic_polynomial(contact, motor):
    """eig(A) against the roots of det Z(s) of eqs. (9), (11), (4), (5), (14), (18)."""
    worst = 0.0
    for lam in LAMS:
        for ms in MASSES:
            for kv in (False, True):
                plant = _plant(lam, ms, kelvin_voigt=kv)
                A = linear_matrices(plant, contact, motor)[0]
                worst = max(worst, eigen_relative_error(
                    A, characteristic_polynomial(plant, contact, motor)))
    assert worst < 1e-8


@pytest.mark.parametrize("ms", MASSES)
def test_free_link_with_motor_held_is_sqrt_c_over_ml2(ms):
    plant = _plant(0.8, ms)
    eig = np.linalg.eigvals(linear_matrices(plant, False, "held")[0])
    wn = free_link_frequency(plant)
    li = plant.link
    assert wn == pytest.approx(math.sqrt(li.stiffness / (li.tip_mass * li.length**2)))
    np.testing.assert_allclose(np.sort(eig.imag), [-wn, wn], rtol=1e-12)
    np.testing.assert_allclose(eig.real, 0.0, atol=1e-12 * wn)
    # Kelvin–Voigt: s² + (cτ/(m l²)) s + c/(m l²)
    kv = _plant(0.8, ms, kelvin_voigt=True)
    tau = kv.link.damping_time
    roots = np.roots([1.0, tau * wn**2, wn**2])
    eig = np.linalg.eigvals(linear_matrices(kv, False, "held")[0])
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(roots), rtol=1e-12)


def test_spec_fastest_contact_rates():
    """spec §2: the fastest eigenvalue is about −200 s⁻¹ at λ = 0.7, −255 s⁻¹ at 0.8."""
    for lam, rate in ((0.7, 200.0), (0.8, 255.0)):
        eig = np.linalg.eigvals(linear_matrices(_plant(lam), True)[0])
        assert -np.min(eig.real) == pytest.approx(rate, rel=0.02)
        assert np.all(eig.real < 0)  # the pressing arm with a slipping motor is stable


def test_contact_equilibrium_is_at_rest():
    plant = _plant(0.7, coulomb=0.0)
    x, u = contact_equilibrium(plant, 20.0)
    full = _full_state(state_names(True), x, plant.environment.surface_angle)
    p = plant_vector(plant)
    mode = np.array([1, 1], dtype=np.int64)
    dx, y = np.zeros(NX), np.zeros(NY)
    rhs(full, mode, u, p, dx)
    outputs(full, mode, p, y)
    np.testing.assert_allclose(dx, 0.0, atol=1e-10)
    assert y[Y_FE] == pytest.approx(20.0, rel=1e-12)


def test_bad_inputs():
    with pytest.raises(ParameterError, match="motor"):
        linear_matrices(_plant(), True, "stuck")
    beam = plant_preset("paper", contact_ratio=0.8, link_model="beam")
    with pytest.raises(ParameterError, match="lumped"):
        linear_matrices(beam, True)


# ---------------------------------------------------------------- python-control
def test_state_space_names_and_dc_gain():
    control = pytest.importorskip("control")
    from flexarm.analysis.linear import OUTPUTS, bode_figure, linear_model

    plant = _plant(0.8)
    sys = linear_model(plant, True)
    assert list(sys.state_labels) == list(state_names(True))
    assert list(sys.input_labels) == ["u", "friction_torque"]
    assert list(sys.output_labels) == list(OUTPUTS)
    # at DC the motor torque goes into the surface: F_e = K n u/(λl) (eqs. 5, 18)
    g = control.dcgain(sys)
    kn = plant.motor.torque_constant * plant.motor.gear_ratio
    lam_l = plant.environment.contact_ratio * plant.link.length
    assert g[OUTPUTS.index("contact_force"), 0] == pytest.approx(kn / lam_l, rel=1e-9)
    x1, u1 = contact_equilibrium(plant, 21.0)
    x0, u0 = contact_equilibrium(plant, 20.0)
    assert g[OUTPUTS.index("theta_t"), 0] == pytest.approx((x1[2] - x0[2]) / (u1 - u0), rel=1e-9)
    assert len(bode_figure(plant).axes) == 4


@pytest.fixture(scope="module")
def near_surface():
    plant = _plant(0.8)  # Γ_c = 1 N·m: the comparison holds while the motor keeps slipping
    th0 = plant.environment.surface_angle - 0.01
    return plant, InitialState(motor_angle=th0, tip_angle=th0)


def test_step_free_matches_nonlinear():
    pytest.importorskip("control")
    from flexarm.analysis.linear import step_comparison

    r = step_comparison(_plant(0.8), contact=False, u0=-2.0, du=-0.1, t_step=0.5, duration=1.5)
    assert r["modes_constant"]
    assert np.max(np.abs(r["tip_angle_linear"])) > 1e-3
    assert r["tip_angle_rel_error"] < 1e-8


def test_step_contact_matches_nonlinear(near_surface):
    pytest.importorskip("control")
    from flexarm.analysis.linear import step_comparison

    plant, ini = near_surface
    x, u = contact_equilibrium(plant, 20.0)
    r = step_comparison(plant, contact=True, u0=u, du=0.05 * u, t_step=2.0, duration=3.0,
                        initial=ini)
    assert r["modes_constant"]
    assert np.max(np.abs(r["contact_force_linear"])) > 0.5  # N
    assert r["tip_angle_rel_error"] < 1e-7 and r["contact_force_rel_error"] < 1e-7


def test_step_into_stiction_is_outside_the_linear_model(near_surface):
    """A small step down stops the motor; stiction then holds it: the linear model fails."""
    pytest.importorskip("control")
    from flexarm.analysis.linear import step_comparison

    plant, ini = near_surface
    x, u = contact_equilibrium(plant, 20.0)
    r = step_comparison(plant, contact=True, u0=u, du=-0.2 * u, t_step=2.0, duration=3.0,
                        initial=ini)
    assert not r["modes_constant"]
    assert r["contact_force_rel_error"] > 0.5
