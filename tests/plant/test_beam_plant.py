"""The distributed-mass beam plant (flexarm.plant.beam_plant, PLANT_BEAM) in the engine.

Reference numbers measured on this code (paper preset, EI = c l/3, ρA × g, 10 elements):

* reduced clamped frequencies vs the closed-form frequency equation (3 modes + static
  correction): relative errors 2.7e-9, 1.6e-5, 1.7e-4;
* static contact (motor stuck, in contact): θc − θm, θt − θm and Γ_l = λl F_e within 1e-9
  of cantilever theory at nodal contact points (λ = 0.5, 0.8, 1), 3.7e-5 at the contact
  point for an off-node λ = 0.75 (the tip stays exact); without the static-correction
  vector 0.5 % (θc) and 4.5 % (Γ_l) at λ = 0.5;
* light beam (μ = ρA l/m = 1e-4, one mode) vs the lumped plant, PD on the paper
  trajectory for 2.9 s: max |Δθt|/max|θt| = 1.1e-6, deflection θt − θm 8e-5,
  Γ_l 8e-5, all ∝ μ (1.1e-5, 8e-4, 8e-4 at μ = 1e-3);
* energy, u = 0, v = Γ_c = 0, free, 5 s: max |E/E0 − 1| = 2.8e-9 (5 RK4 sub-steps);
* compiled vs checking (PD ramp into the surface, 1 s, 5 auto sub-steps): worst signal
  Γ_l 5.4e-6 (λ = 0.8), 9.1e-6 (λ = 1) of its peak, F_e 4.8e-6 / 6.3e-7, angles ≤ 7.5e-8;
  event times within 4e-9 s;
* strain-gauge Γ_l vs hub reaction: 1.3 % of the peak in the impact transient (7.2 %
  without the static-correction vector), equal in statics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.control.pd import HoldVoltage, PDController
from flexarm.control.trajectory import PaperTrajectory, RampTrajectory
from flexarm.errors import ParameterError
from flexarm.params import BeamModelParams, InitialState, PlantParams, SimSettings, plant_preset
from flexarm.plant import beam_plant
from flexarm.plant.beam import cantilever_deflection, closed_form_frequencies
from flexarm.plant.layout import (
    B_NR,
    BA_DAMP,
    BA_W2,
    EV_CONTACT,
    NP,
    NY,
    P_GC,
    P_KIND,
    P_L,
    P_THE,
    P_V,
    P_VE,
    PLANT_BEAM,
    Y_FE,
    Y_GL,
    Y_THC,
    Y_THM,
    Y_THT,
)
from flexarm.plant.model import (
    apply_event,
    fastest_rate,
    initial_mode,
    initial_state,
    outputs,
    plant_vector,
    rhs,
    state_size,
)
from flexarm.sim.engine import simulate
from flexarm.plant.model import compiled


def beam_plant_params(lam=0.8, *, link=None, environment=None, **beam) -> PlantParams:
    """The paper preset with the beam link model; ``beam`` overrides BeamModelParams fields."""
    pl = plant_preset("paper", contact_ratio=lam, link_model="beam")
    update = {"beam": pl.beam.model_copy(update=beam)}
    if link:
        update["link"] = pl.link.model_copy(update=link)
    if environment:
        update["environment"] = pl.environment.model_copy(update=environment)
    return pl.model_copy(update=update)


def static_contact(p, thm):
    """Equilibrium with the motor stuck at θm and the contact closed: solve η̈(η) = 0.

    The plant's own rhs is linear in η; its Jacobian is taken by finite differences.
    Returns (x, y) with the measurement vector y of :func:`outputs`.
    """
    r = int(p[NP + B_NR])
    n = state_size(p)
    mode = np.array([1, 0], dtype=np.int64)
    x = np.zeros(n)
    x[0] = thm

    def acc(xx):
        dx = np.zeros(n)
        rhs(xx, mode, 0.0, p, dx)
        return dx[2 + r: 2 + 2 * r]

    f0 = acc(x)
    A = np.zeros((r, r))
    for j in range(r):
        xj = x.copy()
        xj[2 + j] += 1e-6
        A[:, j] = (acc(xj) - f0) / 1e-6
    x[2: 2 + r] = np.linalg.solve(A, -f0)
    assert np.max(np.abs(acc(x))) < 1e-8 * np.max(np.abs(f0))
    y = np.zeros(NY)
    outputs(x, mode, p, y)
    return x, y


# --------------------------------------------------------------------------- vector, params
def test_plant_vector_layout_and_state_size():
    p = plant_vector(beam_plant_params())
    assert p[P_KIND] == PLANT_BEAM
    r = int(p[NP + B_NR])
    assert r == 4  # n_modes = 3 plus the static-correction vector
    assert state_size(p) == 2 * r + 3
    assert p.size == NP + 10 + 7 * r
    p1 = plant_vector(beam_plant_params(static_correction=False))
    assert int(p1[NP + B_NR]) == 3 and state_size(p1) == 9


def test_beam_params_validation():
    with pytest.raises(ParameterError, match=r"n_modes = 9.*valid range \[1, 8\]"):
        BeamModelParams(mass_per_length=0.5, n_elements=4, n_modes=9)
    with pytest.raises(ParameterError, match="mass_per_length"):
        BeamModelParams(mass_per_length=0.0)
    pl = plant_preset("paper")
    with pytest.raises(ParameterError, match="needs the beam section"):
        PlantParams(motor=pl.motor, friction=pl.friction, link=pl.link,
                    environment=pl.environment, link_model="beam", beam=None)


def test_lumped_refuses_tip_contact_and_points_to_the_beam():
    with pytest.raises(ParameterError, match='link_model = "beam"'):
        plant_preset("paper", contact_ratio=1.0)
    plant_preset("paper", contact_ratio=1.0, link_model="beam")  # accepted


# --------------------------------------------------------------------------- frequencies
@pytest.mark.parametrize("static_correction", [True, False])
def test_reduced_frequencies_match_closed_form(static_correction):
    p = plant_vector(beam_plant_params(static_correction=static_correction))
    exact = closed_form_frequencies(beam_plant.beam_properties(p), 3)
    got = beam_plant.modal_frequencies(p)[:3]
    rel = got / exact - 1.0
    assert np.all(np.abs(rel) < 5e-3)  # the tolerance, 0.5 %
    assert np.all(rel > -1e-12)  # Ritz values are upper bounds
    assert abs(rel[0]) < 1e-8  # measured 2.7e-9


def test_first_frequency_converges_with_elements_and_modes():
    base = plant_vector(beam_plant_params(static_correction=False))
    exact = closed_form_frequencies(beam_plant.beam_properties(base), 1)[0]
    errs = [beam_plant.modal_frequencies(plant_vector(
        beam_plant_params(n_elements=ne, n_modes=1, static_correction=False)))[0] / exact - 1
        for ne in (1, 2, 4, 8)]
    assert np.all(np.diff(errs) < 0) and errs[-1] < 1e-7
    # more kept modes do not change a mode that is already kept (exact modal truncation)
    w1 = [beam_plant.modal_frequencies(plant_vector(beam_plant_params(n_modes=k)))[0]
          for k in (1, 2, 3, 5)]
    np.testing.assert_allclose(w1, w1[-1], rtol=1e-12)


def test_auto_substeps_follow_the_fastest_mode():
    p = plant_vector(beam_plant_params())
    w = beam_plant.modal_frequencies(p)
    # the fastest eigenvalue is the highest kept mode, slightly raised by contact
    assert w[-1] <= fastest_rate(p) < 1.05 * w[-1]
    r = simulate(beam_plant_params(), HoldVoltage(voltage=0.0), SimSettings(duration=0.01))
    assert r.substeps == math.ceil(1e-3 * fastest_rate(p) / 0.25)
    assert r.substeps <= 6  # n_modes = 3 (+ correction) stays cheap


# --------------------------------------------------------------------------- statics
@pytest.mark.parametrize("lam, tol", [(0.5, 1e-8), (0.8, 1e-8), (1.0, 1e-8), (0.75, 1e-4)])
def test_static_contact_matches_beam_theory(lam, tol):
    p = plant_vector(beam_plant_params(lam))
    x, y = static_contact(p, p[P_THE] + 0.05)
    F = y[Y_FE]
    assert F > 1.0
    l = p[P_L]
    a = lam * l
    EI = beam_plant.beam_properties(p).flexural_rigidity
    w_c = cantilever_deflection(EI, a, -F, a)  # the surface pushes back with −F_e
    w_t = cantilever_deflection(EI, a, -F, l)
    assert (y[Y_THC] - y[Y_THM]) / (w_c / a) == pytest.approx(1.0, abs=tol)
    assert (y[Y_THT] - y[Y_THM]) / (w_t / l) == pytest.approx(1.0, abs=1e-8)
    assert y[Y_GL] / (a * F) == pytest.approx(1.0, abs=1e-8)  # root moment = λl F_e
    # the lumped model's static shapes with c = 3EI/l (spec/lumped closed forms)
    c = 3 * EI / l
    assert (y[Y_THC] - y[Y_THM]) / (-lam**2 * l * F / c) == pytest.approx(1.0, abs=tol)
    assert (y[Y_THT] - y[Y_THM]) / (-lam**2 * (3 - lam) * l * F / (2 * c)) == pytest.approx(
        1.0, abs=1e-8)


def test_static_contact_without_correction_is_truncated():
    p = plant_vector(beam_plant_params(0.5, static_correction=False))
    x, y = static_contact(p, p[P_THE] + 0.05)
    a = 0.5 * p[P_L]
    assert abs(y[Y_GL] / (a * y[Y_FE]) - 1.0) > 1e-2  # measured 4.5 %: why the default is on


def test_light_beam_static_contact_is_the_lumped_one():
    """ρA → 0: the static contact deflections are the lumped closed forms (they do not
    depend on ρA at all: statics of the same EI)."""
    m, l = 2.504, 0.98
    p = plant_vector(beam_plant_params(0.8, mass_per_length=1e-6 * m / l))
    x, y = static_contact(p, p[P_THE] + 0.02)
    c = 3 * beam_plant.beam_properties(p).flexural_rigidity / l
    F = y[Y_FE]
    assert (y[Y_THC] - y[Y_THM]) == pytest.approx(-0.64 * l * F / c, rel=1e-7)
    assert (y[Y_THT] - y[Y_THM]) == pytest.approx(-0.64 * 2.2 * l * F / (2 * c), rel=1e-7)


# --------------------------------------------------------------------------- light-beam dynamics
@pytest.mark.parametrize("mu, tol_tip, tol_defl", [(1e-3, 2e-5, 1.5e-3), (1e-4, 2e-6, 1.5e-4)])
def test_light_beam_tip_response_approaches_lumped(mu, tol_tip, tol_defl):
    """Same PD loop, free motion (2.9 s, before contact): the beam with μ = ρA l/m → 0
    tracks the lumped plant, the error falling ∝ μ (measured: tip 1.1e-5 / 1.1e-6,
    deflection 8.0e-4 / 8.0e-5 at μ = 1e-3 / 1e-4)."""
    lump = plant_preset("paper", contact_ratio=0.8)
    ctrl = PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory())
    st = SimSettings(duration=2.9)
    rl = simulate(lump, ctrl, st).raise_for_status()
    beam = beam_plant_params(0.8, mass_per_length=mu * lump.link.tip_mass / lump.link.length,
                             n_modes=1, static_correction=False)
    rb = simulate(beam, ctrl, st).raise_for_status()
    assert rb.substeps == rl.substeps == 1 or rb.substeps <= 2
    tip = np.max(np.abs(rb["tip_angle"] - rl["tip_angle"])) / np.max(np.abs(rl["tip_angle"]))
    dl = rl["tip_angle"] - rl["motor_angle"]
    db = rb["tip_angle"] - rb["motor_angle"]
    defl = np.max(np.abs(db - dl)) / np.max(np.abs(dl))
    gl = (np.max(np.abs(rb["coupling_torque"] - rl["coupling_torque"]))
          / np.max(np.abs(rl["coupling_torque"])))
    assert tip < tol_tip
    assert defl < tol_defl
    assert gl < tol_defl


# --------------------------------------------------------------------------- energy
def _run_energy(p, x0, u, n_ticks, nsub, T=1e-3):
    x = x0.copy()
    mode = np.zeros(2, dtype=np.int64)
    initial_mode(x, p, mode)
    ev_t = np.zeros(1000)
    ev_code = np.zeros(1000, dtype=np.int64)
    n_ev = np.zeros(2, dtype=np.int64)
    E = [beam_plant.mechanical_energy(x, mode, p)]
    for k in range(n_ticks):
        compiled(p).advance(x, mode, u, p, k * T, T, nsub, ev_t, ev_code, np.zeros(0), n_ev, 64)
        E.append(beam_plant.mechanical_energy(x, mode, p))
    return np.array(E), mode, n_ev[0], ev_code[: n_ev[0]]


def test_energy_is_conserved_without_input_and_damping():
    p = plant_vector(beam_plant_params()).copy()
    p[P_V] = 0.0
    p[P_GC] = 0.0
    p[P_THE] = 10.0  # never touches
    x0 = initial_state(p, InitialState(tip_angle=0.05, motor_rate=0.3))
    E, mode, n_ev, _ = _run_energy(p, x0, 0.0, 3000, nsub=5)
    assert n_ev == 0 and mode[1] == 1
    assert np.max(np.abs(E / E[0] - 1.0)) < 1e-8  # measured 2.8e-9 over 5 s (3 s here)


def test_energy_is_conserved_in_bilateral_contact_without_damping():
    """Glued contact with a vanishing surface damper: the spring k_e is conservative."""
    pl = beam_plant_params(environment={"contact_law": "bilateral"})
    p = plant_vector(pl).copy()
    p[P_V] = 0.0
    p[P_GC] = 0.0
    p[P_VE] = 1e-12
    x0 = initial_state(p, InitialState(motor_angle=p[P_THE] + 0.01, motor_rate=0.2))
    E, mode, n_ev, _ = _run_energy(p, x0, 0.0, 2000, nsub=8)
    assert mode[0] == 1
    assert np.max(np.abs(E / E[0] - 1.0)) < 1e-7


@pytest.mark.parametrize("case", ["modal_damping", "kelvin_voigt", "friction+contact"])
def test_energy_never_increases_with_dissipation(case):
    if case == "modal_damping":
        pl = beam_plant_params(modal_damping=0.02)
    elif case == "kelvin_voigt":
        pl = beam_plant_params(link={"kelvin_voigt": True})
    else:
        pl = beam_plant_params()
    p = plant_vector(pl).copy()
    if case != "friction+contact":
        p[P_V] = 0.0
        p[P_GC] = 0.0
        p[P_THE] = 10.0
        x0 = initial_state(p, InitialState(tip_angle=0.05, motor_rate=0.3))
    else:  # hits the surface, separates, sticks: v, Γ_c and v_e all dissipate
        x0 = initial_state(p, InitialState(motor_angle=p[P_THE] - 0.02, motor_rate=0.5,
                                           tip_angle=p[P_THE] - 0.02, tip_rate=0.5))
    E, mode, n_ev, codes = _run_energy(p, x0, 0.0, 2000, nsub=5)
    if case == "friction+contact":
        assert EV_CONTACT in codes  # the contact really happened
    assert np.all(np.diff(E) <= 1e-9 * E[0])
    assert E[-1] < 0.9 * E[0]


def test_damping_coefficients():
    p = plant_vector(beam_plant_params(modal_damping=0.03))
    w = np.sqrt(beam_plant.tail(p, BA_W2))
    np.testing.assert_allclose(beam_plant.tail(p, BA_DAMP), 2 * 0.03 * w, rtol=1e-14)
    pl = beam_plant_params(link={"kelvin_voigt": True})
    p = plant_vector(pl)
    tau = pl.link.damping_time
    assert tau > 0
    np.testing.assert_allclose(beam_plant.tail(p, BA_DAMP), tau * beam_plant.tail(p, BA_W2),
                               rtol=1e-14)


# --------------------------------------------------------------------------- paths agree
RAMP = PDController(kp=200.0, kd=20.0, trajectory=RampTrajectory(end=math.radians(30.0),
                                                                 t_end=0.6))


@pytest.mark.parametrize("lam", [0.8, 1.0])
def test_compiled_matches_checking_on_a_contact_run(lam):
    pl = beam_plant_params(lam)
    st = SimSettings(duration=1.0)
    chk = simulate(pl, RAMP, st, method="checking").raise_for_status()
    fast = simulate(pl, RAMP, st).raise_for_status()
    kinds = [e.kind for e in fast.events]
    assert "contact" in kinds
    assert kinds == [e.kind for e in chk.events]
    assert max(abs(a.time - b.time)
               for a, b in zip(fast.events, chk.events, strict=True)) < 1e-7  # measured 3.8e-9
    np.testing.assert_array_equal(fast["contact"], chk["contact"])
    for name in ("motor_angle", "tip_angle", "contact_angle", "contact_force",
                 "coupling_torque", "applied_voltage"):
        err = np.max(np.abs(fast[name] - chk[name])) / np.max(np.abs(chk[name]))
        assert err < 3e-5, (name, err)  # measured ≤ 9.1e-6 (coupling torque)


def test_compiled_and_python_paths_identical_on_the_beam():
    pl = beam_plant_params(0.8)
    st = SimSettings(duration=1.0)
    fast = simulate(pl, RAMP, st)
    loop = simulate(pl, RAMP, st, method="python")
    for name in fast.signals:
        np.testing.assert_array_equal(loop[name], fast[name])
    np.testing.assert_array_equal(loop.final_state, fast.final_state)


def test_tip_contact_runs_and_contact_point_is_the_tip():
    r = simulate(beam_plant_params(1.0), RAMP, SimSettings(duration=1.0)).raise_for_status()
    assert np.isfinite(r.contact_time)
    np.testing.assert_allclose(r["contact_angle"], r["tip_angle"], rtol=0, atol=1e-15)
    assert r["contact_force"].max() > 1.0
    assert len(r.final_state) == 11


def test_initial_tip_deflection_is_reproduced():
    p = plant_vector(beam_plant_params())
    x = initial_state(p, InitialState(motor_angle=0.1, tip_angle=0.12))
    y = np.zeros(NY)
    outputs(x, np.zeros(2, dtype=np.int64), p, y)
    assert y[Y_THM] == 0.1
    assert y[Y_THT] == pytest.approx(0.12, abs=1e-12)  # the static tip shape is in the span


def test_event_switch_keeps_state_and_sets_surface():
    p = plant_vector(beam_plant_params())
    x = initial_state(p, InitialState(motor_angle=p[P_THE] + 0.01, tip_angle=p[P_THE] + 0.01))
    mode = np.zeros(2, dtype=np.int64)
    x0 = x.copy()
    apply_event(EV_CONTACT, x, mode, 0.0, p)
    assert mode[0] == 1
    np.testing.assert_array_equal(x[:-1], x0[:-1])
    assert x[-1] == pytest.approx(0.01, abs=1e-12)


def test_batch_runs_beam_variants():
    """sim/batch stacks beam plant vectors unchanged (same n_modes within a batch)."""
    from flexarm.sim.batch import simulate_batch

    plants = [beam_plant_params(0.8), beam_plant_params(1.0)]
    st = SimSettings(duration=1.0)
    br = simulate_batch(plants, RAMP, st)
    assert list(br.status) == ["completed", "completed"]
    single = simulate(plants[1], RAMP, st)
    np.testing.assert_allclose(br.final_state[1], single.final_state, rtol=0, atol=1e-12)


def test_strain_gauge_reading_tracks_the_hub_reaction():
    """Γ_l output (root moment −EI w''(0) of the modes) vs the torque the hub feels
    (J_eff θ̈m + Γ₀), on a PD ramp into the surface (λ = 0.8, 1.2 s): they differ by what
    the truncated modes miss in the impact transient."""
    from flexarm.plant.layout import Y_DTHM
    from flexarm.plant.model import update_mode_for_input

    worst = {}
    for sc in (True, False):
        p = plant_vector(beam_plant_params(0.8, static_correction=sc))
        x = initial_state(p, InitialState())
        mode = np.zeros(2, dtype=np.int64)
        initial_mode(x, p, mode)
        ev_t = np.zeros(1000)
        ev_code = np.zeros(1000, dtype=np.int64)
        n_ev = np.zeros(2, dtype=np.int64)
        y = np.zeros(NY)
        gauge, hub = [], []
        for k in range(1200):
            outputs(x, mode, p, y)
            e = math.radians(30.0) * min(k * 1e-3 / 0.6, 1.0) - y[Y_THM]
            u = float(np.clip(200.0 * e - 20.0 * y[Y_DTHM], -10.0, 10.0))
            update_mode_for_input(x, mode, u, p)
            outputs(x, mode, p, y)
            gauge.append(y[Y_GL])
            hub.append(beam_plant.hub_torque(x, mode, u, p))
            compiled(p).advance(x, mode, u, p, k * 1e-3, 1e-3, 5, ev_t, ev_code, np.zeros(0), n_ev,
                                64)
            n_ev[0] = 0
        gauge, hub = np.array(gauge), np.array(hub)
        worst[sc] = np.max(np.abs(gauge - hub)) / np.max(np.abs(hub))
    assert worst[True] < 0.02  # measured 1.3 %
    assert worst[False] > 2 * worst[True]  # measured 7.2 %: the truncated contact shape
