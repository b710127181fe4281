"""The voltage replay holds u_k over [t_k, t_{k+1}): the engine's sample-and-hold
convention, pinned to the controller that defines it (TickRamp, u_k = slope·k)."""

from __future__ import annotations

import numpy as np

from flexarm.control.pd import TickRamp
from flexarm.control.replay import VoltageReplay
from flexarm.params import SimSettings, plant_preset
from flexarm.sim.engine import simulate


def test_replaying_a_ramp_is_the_ramp_bit_for_bit():
    plant, settings = plant_preset("paper"), SimSettings(duration=0.5)
    ramp = simulate(plant, TickRamp(slope=0.01), settings)
    u = 0.01 * np.arange(settings.n_ticks + 1)
    replay = simulate(plant, VoltageReplay(voltage=u), settings)
    for name in ("motor_angle", "tip_angle", "applied_voltage", "coupling_torque"):
        np.testing.assert_array_equal(replay.signals[name], ramp.signals[name])
    np.testing.assert_array_equal(replay.signals["command_voltage"], u)


def test_the_synthetic_log_is_what_the_engines_controllers_measure():
    """excite's measured_signals against the engine's own sensor model: a Python
    controller records what it is given (encoder quantum, θ̇m by difference, Γ_l noise)."""
    from flexarm.identification.excite import measured_signals
    from flexarm.params import SensorParams
    from flexarm.plant.layout import Y_DTHM, Y_GL, Y_THM

    class Recorder:
        def __init__(self):
            self.seen = []

        def step(self, k, t, y):
            self.seen.append((y[Y_THM], y[Y_DTHM], y[Y_GL]))
            return 2.0 if k < 200 else -1.0

    sensors = SensorParams(encoder_resolution=1e-3, velocity="difference",
                           torque_noise_std=0.05, torque_offset=0.1, seed=7)
    rec = Recorder()
    res = simulate(plant_preset("paper"), rec, SimSettings(duration=0.5), method="python",
                   sensors=sensors)
    seen = np.array(rec.seen)
    got = measured_signals(res, sensors)
    np.testing.assert_allclose(got["motor_angle"], seen[:, 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(got["motor_rate"], seen[:, 1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got["coupling_torque"], seen[:, 2], rtol=0, atol=1e-12)
