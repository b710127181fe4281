"""Energy bookkeeping of the lumped plant with u = 0 (spec §2).

With the amplifier at 0 V nothing feeds the arm, so the mechanical energy
(motor + tip kinetic, beam strain, surface spring; ``mechanical_energy``) can only be
dissipated — by viscous friction v, Coulomb friction Γ_c, the surface damper v_e and
Kelvin–Voigt beam damping τ. The tests evaluate it on the *logged* samples.

Reconstructing the state from the signals: x = (θm, θ̇m, θt, θ̇t, θc, s) with s the surface
deflection. In contact s = θc − θe exactly (the kernel sets s = θc − θe at the contact event
and integrates both with the same rate θ̇c). In free motion s is not logged:

* before the first contact the surface is at rest, s = 0 exactly;
* after a separation the massless surface relaxes on its own (ṡ = −(k_e/v_e) s, decoupled
  from the arm), so its energy can only decay. We leave it out of the free-motion total:
  that makes the total drop at a separation (allowed) and, at a later re-contact, come back
  up by the residual surface energy ½ k_e (λ l s)², s = s_sep·exp(−(k_e/v_e) Δt). With
  k_e/v_e = 100 s⁻¹ and a free flight Δt ≥ 0.3 s that residual is below e⁻⁶⁰ ≈ 1e-26 of
  its value at separation, far below the round-off tolerance. The tests check Δt ≥ 0.3 s
  whenever a free sample lies between a separation and the next contact.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, simpson

from flexarm.control.pd import HoldVoltage
from flexarm.params import InitialState, SimSettings, plant_preset
from flexarm.plant.layout import (
    EV_SEPARATION,
    MODE_CONTACT,
    P_C,
    P_KE,
    P_L,
    P_LAM,
    P_M,
    P_TAU,
    P_THE,
    P_VE,
    X_DTHM,
    X_DTHT,
    X_S,
    X_THC,
    X_THM,
    X_THT,
)
from flexarm.plant.model import apply_event
from flexarm.plant.lumped import (
    free_shape_angle,
    link_contact,
    link_outputs,
    mechanical_energy,
    plant_array,
)
from flexarm.sim.engine import simulate

#: shortest free flight before a re-contact for which the residual argument above holds [s]
MIN_FREE_FLIGHT = 0.3


def _plant(surface_angle, kelvin_voigt=False, coulomb=1.0, law="unilateral"):
    base = plant_preset("paper", contact_ratio=0.8)
    return base.replace(
        friction={"coulomb_torque": coulomb, "law": "karnopp"},
        link=dict(base.link.model_dump(), kelvin_voigt=kelvin_voigt),
        environment=dict(base.environment.model_dump(), surface_angle=surface_angle,
                         contact_law=law),
    )


def logged_energy(res, p):
    """Mechanical energy at every logged sample (surface term only in contact, see above)."""
    s = res.signals
    the = res.plant.environment.surface_angle
    energy = np.empty(len(s["time"]))
    for k in range(len(energy)):
        contact = int(s["contact"][k])
        x = np.array([s["motor_angle"][k], s["motor_rate"][k], s["tip_angle"][k],
                      s["tip_rate"][k], s["contact_angle"][k],
                      s["contact_angle"][k] - the if contact else 0.0])
        mode = np.array([contact, int(s["slip"][k])], dtype=np.int64)
        energy[k] = mechanical_energy(x, mode, p)
    return energy


def check_surface_residual_negligible(res):
    """Every re-contact reached through a logged free sample comes long enough after the
    separation before it that the omitted surface energy has decayed by ≥ e⁻⁴⁰."""
    t = res["time"]
    relax = res.plant.environment.relaxation_time  # v_e/k_e = 0.01 s (paper preset)
    last_sep = None
    for ev in res.events:
        if ev.kind == "separation":
            last_sep = ev.time
        elif ev.kind == "contact" and last_sep is not None:
            if np.any((t > last_sep) & (t < ev.time)):
                assert ev.time - last_sep >= MIN_FREE_FLIGHT, (last_sep, ev.time)
                assert 2 * (ev.time - last_sep) / relax >= 40
            last_sep = None


def assert_never_increases(energy, rtol=1e-12):
    increase = np.diff(energy)
    worst = int(np.argmax(increase))
    assert increase[worst] <= rtol * energy[0], (
        f"energy rose by {increase[worst]:.3e} J between samples {worst} and {worst + 1} "
        f"(E0 = {energy[0]:.6g} J)")


# Scenario: motor and tip start at 0.5 rad/s towards a surface 0.05 rad away, u = 0.
# Events (compiled and checking agree): contact 0.110, separation 0.209, stop 0.307, stop
# 0.703, contact 0.750, separation 0.840, ..., stick/slip (stop/breakaway) until 3 s.
START = InitialState(motor_rate=0.5, tip_rate=0.5)
SURFACE = 0.05


@pytest.mark.parametrize("method", ["compiled", "checking"])
def test_energy_never_increases_with_friction_and_contact(method):
    plant = _plant(SURFACE)
    p = plant_array(plant)
    res = simulate(plant, HoldVoltage(voltage=0.0), SimSettings(duration=3.0), initial=START,
                   method=method).raise_for_status()
    kinds = [e.kind for e in res.events]
    for kind in ("contact", "separation", "stop", "breakaway"):
        assert kind in kinds
    assert kinds.count("contact") >= 2
    check_surface_residual_negligible(res)
    energy = logged_energy(res, p)
    # measured: largest rise 3e-17 J (compiled) / 4e-17 J (checking) for E0 = 1.53 J;
    # 98 % of the energy is dissipated by 3 s
    assert_never_increases(energy)
    assert energy[-1] < 0.05 * energy[0]


@pytest.mark.parametrize("law", ["unilateral", "bilateral"])
def test_energy_never_increases_with_kelvin_voigt_without_separation(law):
    """KV beam damping on, free motion only (far surface) or glued contact: no separation."""
    surface = 1.0 if law == "unilateral" else SURFACE
    plant = _plant(surface, kelvin_voigt=True, law=law)
    p = plant_array(plant)
    assert p[P_TAU] > 0
    res = simulate(plant, HoldVoltage(voltage=0.0), SimSettings(duration=3.0),
                   initial=InitialState(motor_rate=0.5, tip_rate=0.5, tip_angle=-0.03)
                   ).raise_for_status()
    kinds = [e.kind for e in res.events]
    assert "separation" not in kinds
    assert ("contact" in kinds) == (law == "bilateral")
    assert_never_increases(logged_energy(res, p))


# Regression: lumped.apply_event(EV_SEPARATION) used to reset θc to the static free shape even
# with τ > 0, where F_e = 0 only gives z + τ ż = 0; θc and the surface jumped, contact re-closed
# at once and the energy rose by 2.4e-3 J at t ≈ 0.2064 s in this very scenario.
def test_energy_never_increases_with_kelvin_voigt_and_separation():
    plant = _plant(SURFACE, kelvin_voigt=True)
    p = plant_array(plant)
    res = simulate(plant, HoldVoltage(voltage=0.0), SimSettings(duration=3.0), initial=START
                   ).raise_for_status()
    assert "separation" in [e.kind for e in res.events]
    check_surface_residual_negligible(res)
    assert_never_increases(logged_energy(res, p))


def _separating_state(p):
    """A contact state with F_e = 0 exactly (θc solved for; F_e is affine in θc)."""
    m, l, c, tau = p[P_M], p[P_L], p[P_C], p[P_TAU]
    ke, ve, the, lam = p[P_KE], p[P_VE], p[P_THE], p[P_LAM]
    thm, dthm, tht, dtht = 0.45, 0.2, 0.44, 0.35

    def fe(thc):
        return link_contact(thm, dthm, tht, dtht, thc, m, l, c, tau, ke, ve, the, lam)[2]

    f0, f1 = fe(0.0), fe(1.0)
    thc = -f0 / (f1 - f0)
    assert abs(fe(thc)) < 1e-9
    x = np.zeros(6)
    x[X_THM], x[X_DTHM], x[X_THT], x[X_DTHT], x[X_THC] = thm, dthm, tht, dtht, thc
    x[X_S] = thc - the
    return x


@pytest.mark.parametrize("kelvin_voigt", [False, True])
def test_separation_keeps_contact_angle_and_energy_continuous(kelvin_voigt):
    plant = _plant(0.4, kelvin_voigt=kelvin_voigt)
    p = plant_array(plant)
    x = _separating_state(p)
    mode = np.array([1, 1], dtype=np.int64)
    before = x.copy()
    e_before = mechanical_energy(x, mode, p)
    apply_event(EV_SEPARATION, x, mode, 0.0, p)
    assert mode[MODE_CONTACT] == 0
    np.testing.assert_array_equal(x[:4], before[:4])
    assert x[X_THC] == pytest.approx(before[X_THC], abs=1e-12)
    assert x[X_S] == pytest.approx(before[X_S], abs=1e-12)
    assert mechanical_energy(x, mode, p) == pytest.approx(e_before, rel=1e-12)
    shape = free_shape_angle(x[X_THM], x[X_THT], p[P_LAM])
    if not kelvin_voigt:
        # F_e = 0 puts the contact point on the static tip-loaded shape
        assert x[X_THC] == pytest.approx(shape, abs=1e-12)
    else:
        # with τ > 0 it is off the shape (z + τ ż = 0, z ≠ 0 here) and θ̇c is continuous too
        assert abs(x[X_THC] - shape) > 1e-3
        dthc_contact = link_outputs(before, 1, p)[1]
        assert link_outputs(x, 0, p)[1] == pytest.approx(dthc_contact, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("start", [InitialState(tip_angle=0.05),
                                   InitialState(motor_rate=0.2, tip_angle=-0.03)])
def test_energy_loss_equals_viscous_dissipation(start):
    """Γ_c = 0, τ = 0, surface far: the only loss is v n² θ̇m², so E(0) − E(t) = ∫ v n² θ̇m² dt."""
    plant = _plant(1.0, coulomb=0.0)
    p = plant_array(plant)
    vn2 = plant.motor.viscous_friction * plant.motor.gear_ratio ** 2

    def balance(sample_time):
        res = simulate(plant, HoldVoltage(voltage=0.0),
                       SimSettings(duration=2.0, sample_time=sample_time), initial=start
                       ).raise_for_status()
        assert res.events == () and np.all(res["contact"] == 0)
        energy = logged_energy(res, p)
        power = vn2 * res["motor_rate"] ** 2
        dissipated = cumulative_trapezoid(power, res["time"], initial=0.0)
        err = np.max(np.abs((energy[0] - energy) - dissipated)) / dissipated[-1]
        simpson_err = abs(energy[0] - energy[-1] - simpson(power, x=res["time"])) / dissipated[-1]
        assert dissipated[-1] > 0.5 * energy[0]  # most of the energy really goes
        assert_never_increases(energy)
        return err, simpson_err

    fine, fine_simpson = balance(1e-4)
    coarse, coarse_simpson = balance(1e-3)
    # trapezoid rule, relative to the dissipated energy — measured: 1.4e-8 / 7.4e-7 at
    # T = 0.1 ms, 1.4e-6 / 7.4e-5 at T = 1 ms (the two starts)
    assert fine < 1e-5
    # the residual is quadrature error, O(T²): 10× smaller T → ~100× smaller residual
    assert 50 < coarse / fine < 200
    # Simpson's rule, O(T⁴) — measured 3e-10 / 4.6e-9 at T = 1 ms
    assert coarse_simpson < 1e-7
