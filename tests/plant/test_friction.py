"""Stick–slip friction (eq. 19, Karnopp by default; spec §2)."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.control.pd import PDController
from flexarm.control.trajectory import PaperTrajectory
from flexarm.params import SimSettings, plant_preset
from flexarm.plant.layout import EV_STOP, MODE_SLIP, P_GC, P_K, P_N, X_DTHM
from flexarm.plant.lumped import link_outputs, motor_accel, plant_array
from flexarm.plant.model import apply_event
from flexarm.sim.engine import simulate

CONTROLLER = PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory())


def _plant(law):
    base = plant_preset("paper", contact_ratio=0.8)
    return base.replace(friction={"coulomb_torque": 1.0, "law": law})


def test_karnopp_stuck_samples_hold_the_net_torque():
    """While stuck: θ̇m = 0, θm constant and |K n u − Γ_l| ≤ Γ_c (u held from the last tick)."""
    plant = _plant("karnopp")
    res = simulate(plant, CONTROLLER, SimSettings(duration=10.0)).raise_for_status()
    kn = plant.motor.torque_constant * plant.motor.gear_ratio
    stuck = np.flatnonzero(res["slip"][1:] == 0) + 1
    assert len(stuck) > 4000  # measured 5192 stuck samples (0–0.025 s and after ~5.1 s)
    assert np.all(res["motor_rate"][stuck] == 0.0)
    hold = kn * res["applied_voltage"][stuck - 1] - res["coupling_torque"][stuck]
    assert np.max(np.abs(hold)) <= plant.friction.coulomb_torque * (1 + 1e-9)  # measured 0.99996
    # θm does not move across a run of stuck samples
    runs = np.split(stuck, np.flatnonzero(np.diff(stuck) != 1) + 1)
    for run in runs:
        assert np.all(res["motor_angle"][run] == res["motor_angle"][run[0]])
    # a breakaway at a tick is caused by the new input exceeding the stiction level
    for ev in res.events:
        k = int(round(ev.time / 1e-3))
        if ev.kind == "breakaway" and abs(ev.time - k * 1e-3) < 1e-12:
            assert abs(kn * res["applied_voltage"][k] - res["coupling_torque"][k]) > 1.0


@pytest.mark.parametrize("law", [
    "karnopp",
    "eq19",
])
def test_stop_event_chooses_a_consistent_slip_direction(law):
    """After a stop the motor either sticks or slips the way its acceleration points."""
    plant = _plant(law)
    p = plant_array(plant)
    rng = np.random.default_rng(11)
    kn = p[P_K] * p[P_N]
    inconsistent = 0
    for _ in range(400):
        x = np.zeros(6)
        x[:5] = rng.normal(size=5) * [0.3, 0.0, 0.3, 0.5, 0.3]
        x[5] = x[4] - plant.environment.surface_angle
        contact = int(rng.integers(0, 2))
        mode = np.array([contact, 1], dtype=np.int64)
        u = rng.uniform(-3.0, 3.0)
        apply_event(EV_STOP, x, mode, u, p)
        assert x[X_DTHM] == 0.0
        slip = mode[MODE_SLIP]
        if slip != 0:
            _, _, _, gl = link_outputs(x, contact, p)
            if slip * motor_accel(u, 0.0, gl, slip, p) <= 0.0:
                inconsistent += 1
        else:
            _, _, _, gl = link_outputs(x, contact, p)
            margin = abs(kn * u - gl)
            if law == "eq19":  # the literal test on K n u, or a net torque below Γ_c
                margin = min(margin, abs(kn * u))
            assert margin <= p[P_GC]
    assert inconsistent == 0


@pytest.mark.parametrize("law", [
    "karnopp",
    "eq19",
])
def test_paper_pd_run_completes_with_either_stick_law(law):
    res = simulate(_plant(law), CONTROLLER, SimSettings(duration=6.0))
    assert res.status == "completed", res.message
