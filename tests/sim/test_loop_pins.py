"""The compiled kernel (one loop instance per model and controller) against the Python loop
that steps the same compiled controller and advance from Python: bit for bit."""

import numpy as np
import pytest

from flexarm.control.apidsmc import APIDSMC
from flexarm.control.pd import PDController
from flexarm.control.trajectory import PaperTrajectory
from flexarm.params import SimSettings, plant_preset
from flexarm.sim.engine import simulate

SETTINGS = SimSettings(duration=4.0)  # free motion, contact at ≈ 3 s, pressing


@pytest.mark.parametrize("lam", [0.7, 0.8])
@pytest.mark.parametrize("which", ["pd", "apidsmc", "no-do"])
def test_kernel_equals_python_loop_bit_for_bit(which, lam):
    plant = plant_preset("paper", contact_ratio=lam)
    if which == "pd":
        ctrl = PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory())
    else:
        ctrl = APIDSMC(nominal=plant, observer=which == "apidsmc")
    fast = simulate(plant, ctrl, SETTINGS)
    slow = simulate(plant, ctrl, SETTINGS, method="python")
    assert fast.status == slow.status == "completed"
    assert any(e.kind == "contact" for e in fast.events)
    for name, values in fast.signals.items():
        np.testing.assert_array_equal(values, slow.signals[name], err_msg=name)
    for name, values in fast.internals.items():
        np.testing.assert_array_equal(values, slow.internals[name], err_msg=name)
    assert [(e.time, e.kind) for e in fast.events] == [(e.time, e.kind) for e in slow.events]
    for a, b in zip(fast.events, slow.events, strict=True):
        np.testing.assert_array_equal(a.state, b.state)
