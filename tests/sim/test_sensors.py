"""Sensing and actuation realism (params.SensorParams, sim/_kernel.py ``sense``), one option each.

What the controller sees is recorded by a Python controller on the Python loop (the
kernel's own per-sample pieces) and, where a compiled controller logs it, on the
compiled path too. The log's signals stay the *true* plant signals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.control.apidsmc import APIDSMC
from flexarm.control.pd import PDController, TickRamp
from flexarm.control.trajectory import PaperTrajectory, trajectory
from flexarm.errors import ParameterError
from flexarm.params import SensorParams, SimSettings, plant_preset
from flexarm.plant.layout import Y_DTHM, Y_GL, Y_THM
from flexarm.sim.engine import simulate

PLANT = plant_preset("paper", contact_ratio=0.8)
SETTINGS = SimSettings(duration=1.0)
T = SETTINGS.sample_time


class Recorder:
    """PD on θm (paper trajectory) that keeps every measurement vector it is given."""

    def __init__(self, kp=200.0, kd=20.0):
        self.kp, self.kd = kp, kd
        self.tr = PaperTrajectory().vector()
        self.seen = []

    def step(self, k, t, y):
        self.seen.append(np.array(y, copy=True))
        thd, dthd, _ = trajectory(self.tr, t)
        return self.kp * (thd - y[Y_THM]) + self.kd * (dthd - y[Y_DTHM])


def _record(sensors, plant=PLANT, settings=SETTINGS):
    rec = Recorder()
    res = simulate(plant, rec, settings, method="python", sensors=sensors).raise_for_status()
    return res, np.array(rec.seen)


# --------------------------------------------------------------------------- encoder
def test_quantised_motor_angle_is_a_multiple_of_the_resolution():
    res_rad = 2 * math.pi / 4096  # a 1024-line encoder, ×4 decoding
    r, seen = _record(SensorParams(encoder_resolution=res_rad))
    thm = seen[:, Y_THM]
    steps = thm / res_rad
    np.testing.assert_allclose(steps, np.round(steps), rtol=0, atol=1e-9)
    # nearest level: within half a quantum of the true (logged) angle
    assert np.max(np.abs(thm - r["motor_angle"])) <= 0.5 * res_rad * (1 + 1e-12)
    assert np.unique(thm).size > 10  # the arm really moved across many levels
    # the log keeps the true angle, which is not quantised
    assert np.any(np.abs(r["motor_angle"] / res_rad - np.round(r["motor_angle"] / res_rad))
                  > 1e-3)


def test_compiled_controller_sees_the_quantised_angle():
    res_rad = 1e-3
    ctrl = PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory())
    r = simulate(PLANT, ctrl, SETTINGS, sensors=SensorParams(encoder_resolution=res_rad))
    measured = r["theta_ref"] - r["error"]  # PD logs e = θd − θm(measured)
    np.testing.assert_allclose(measured / res_rad, np.round(measured / res_rad), rtol=0,
                               atol=1e-6)
    # same sensors, same law on the Python loop: the same run
    _, seen = _record(SensorParams(encoder_resolution=res_rad))
    np.testing.assert_allclose(seen[:, Y_THM], measured, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------- velocity
def test_differenced_velocity_is_the_backward_difference():
    sensors = SensorParams(encoder_resolution=1e-4, velocity="difference")
    _, seen = _record(sensors)
    thm, dthm = seen[:, Y_THM], seen[:, Y_DTHM]
    assert dthm[0] == 0.0  # no previous sample
    np.testing.assert_array_equal(dthm[1:], (thm[1:] - thm[:-1]) / T)


def test_true_velocity_is_untouched_by_the_encoder():
    r, seen = _record(SensorParams(encoder_resolution=1e-3))
    np.testing.assert_array_equal(seen[:, Y_DTHM], r["motor_rate"])


# --------------------------------------------------------------------------- torque
def test_torque_noise_has_the_stated_std_offset_and_seed():
    std, offset = 0.05, 0.2
    sensors = SensorParams(torque_noise_std=std, torque_offset=offset, seed=11)
    settings = SimSettings(duration=4.0)  # 4001 samples
    r, seen = _record(sensors, settings=settings)
    err = seen[:, Y_GL] - r["coupling_torque"]  # the log holds the true Γ_l
    n = err.size
    assert np.mean(err) == pytest.approx(offset, abs=4 * std / math.sqrt(n))
    assert np.std(err, ddof=1) == pytest.approx(std, rel=4 / math.sqrt(2 * n))
    # the sequence is numpy's Generator on SeedSequence(seed): reproducible by anyone
    rng = np.random.default_rng(np.random.SeedSequence(11))
    np.testing.assert_allclose(err - offset, rng.normal(0.0, std, n), rtol=0, atol=1e-12)
    # same seed: bit-identical run; another seed: another sequence
    r2, seen2 = _record(sensors, settings=settings)
    np.testing.assert_array_equal(seen2, seen)
    _, seen3 = _record(sensors.model_copy(update={"seed": 12}), settings=settings)
    assert not np.allclose(seen3[:, Y_GL], seen[:, Y_GL])


def test_offset_only_is_exact():
    r, seen = _record(SensorParams(torque_offset=-0.3))
    np.testing.assert_array_equal(seen[:, Y_GL], r["coupling_torque"] - 0.3)


# --------------------------------------------------------------------------- delay
def test_delay_shifts_the_applied_voltage_by_exactly_one_sample():
    ctrl = TickRamp(slope=0.01)  # u_k = 0.01 k, independent of the measurement
    plain = simulate(PLANT, ctrl, SETTINGS)
    late = simulate(PLANT, ctrl, SETTINGS, sensors=SensorParams(computation_delay=True))
    ua0, ua1 = plain["applied_voltage"], late["applied_voltage"]
    assert ua1[0] == 0.0
    np.testing.assert_array_equal(ua1[1:], ua0[:-1])
    assert not np.array_equal(late["motor_angle"], plain["motor_angle"])


def test_delay_in_closed_loop_applies_last_samples_command():
    rec = Recorder()
    r = simulate(PLANT, rec, SETTINGS, method="python",
                 sensors=SensorParams(computation_delay=True)).raise_for_status()
    seen = np.array(rec.seen)
    tr = PaperTrajectory().vector()
    u_cmd = np.array([200.0 * (trajectory(tr, k * T)[0] - y[Y_THM])
                      + 20.0 * (trajectory(tr, k * T)[1] - y[Y_DTHM])
                      for k, y in enumerate(seen)])
    usat = PLANT.motor.saturation_voltage
    np.testing.assert_allclose(r["applied_voltage"][1:], np.clip(u_cmd[:-1], -usat, usat),
                               rtol=0, atol=1e-12)


# --------------------------------------------------------------------------- ideal
@pytest.mark.parametrize("link_model", ["lumped", "beam"])
def test_ideal_sensors_are_bit_identical_to_none(link_model):
    plant = plant_preset("paper", contact_ratio=0.8, link_model=link_model)
    ctrl = APIDSMC(nominal=plant_preset("paper", contact_ratio=0.8))
    settings = SimSettings(duration=3.5)  # through the first contact
    ideal = SensorParams(encoder_resolution=0.0, velocity="true", torque_noise_std=0.0,
                         torque_offset=0.0, computation_delay=False, seed=123)
    a = simulate(plant, ctrl, settings)
    b = simulate(plant, ctrl, settings, sensors=ideal)  # another seed, but no noise
    for name in a.signals:
        np.testing.assert_array_equal(a[name], b[name])
    for name in a.internals:
        np.testing.assert_array_equal(a[name], b[name])
    assert [(e.kind, e.time) for e in a.events] == [(e.kind, e.time) for e in b.events]


def test_sensor_params_are_validated():
    with pytest.raises(ParameterError, match="encoder_resolution"):
        SensorParams(encoder_resolution=-1e-3)
    with pytest.raises(ParameterError, match="torque_noise_std"):
        SensorParams(torque_noise_std=float("nan"))
    with pytest.raises(ParameterError, match="sensors must be"):
        simulate(PLANT, TickRamp(), SETTINGS, sensors={"encoder_resolution": 1e-3})


def test_seed_alone_keeps_sensing_ideal():
    from flexarm.params import SensorParams

    assert SensorParams(seed=3).ideal
    assert not SensorParams(torque_noise_std=0.1, seed=3).ideal
    assert not SensorParams(torque_offset=0.1).ideal
