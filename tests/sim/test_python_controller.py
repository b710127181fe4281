"""Python controllers: the whole vector y, or the measurements they declare by name."""

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.params import SimSettings, plant_preset
from flexarm.plant.layout import MEASUREMENTS, Y_DTHM, Y_THM
from flexarm.sim.engine import simulate

PLANT = plant_preset("paper", contact_ratio=0.8)
SETTINGS = SimSettings(duration=0.5)


class ArrayPD:
    def step(self, k, t, y):
        return 200.0 * (0.05 - y[Y_THM]) - 20.0 * y[Y_DTHM]


class NamedPD:
    measurements = ("motor_angle", "motor_rate")

    def __init__(self):
        self.seen = None

    def step(self, k, t, m):
        self.seen = sorted(m)
        return 200.0 * (0.05 - m["motor_angle"]) - 20.0 * m["motor_rate"]


def test_declared_measurements_reach_the_controller_by_name():
    a = simulate(PLANT, ArrayPD(), SETTINGS, method="python")
    ctrl = NamedPD()
    b = simulate(PLANT, ctrl, SETTINGS, method="python")
    np.testing.assert_array_equal(a["motor_angle"], b["motor_angle"])
    assert ctrl.seen == ["motor_angle", "motor_rate"]  # only what it declared
    assert [n for n, _ in MEASUREMENTS][Y_THM] == "motor_angle"


def test_unknown_measurement_is_refused():
    class Bad:
        measurements = ("motor_angel",)

        def step(self, k, t, m):
            return 0.0

    with pytest.raises(ParameterError, match="motor_angel"):
        simulate(PLANT, Bad(), SETTINGS, method="python")
