"""A controller defined outside the package runs through simulate, the Python loop, a batch
and the registry by name (entry point), with no flexarm file edited."""

import importlib.metadata as md
from pathlib import Path

import numpy as np
import pytest

from flexarm._jit import cache_dir
from flexarm.control import registry
from flexarm.params import SimSettings, plant_preset
from flexarm.sim.batch import simulate_batch
from flexarm.sim.engine import simulate

from .my_controller import SetpointPD, setpoint_pd_step

SETTINGS = SimSettings(duration=1.5)


def test_own_controller_runs_compiled_and_agrees_with_the_python_loop():
    plant = plant_preset("paper", contact_ratio=0.8)
    ctrl = SetpointPD(0.05, 200.0, 20.0)
    fast = simulate(plant, ctrl, SETTINGS).raise_for_status()
    slow = simulate(plant, ctrl, SETTINGS, method="python").raise_for_status()
    assert abs(fast["motor_angle"][-1] - 0.05) < 2e-3  # the PD reached its set-point
    np.testing.assert_array_equal(fast["motor_angle"], slow["motor_angle"])
    e = fast["setpoint_error"]
    np.testing.assert_allclose(e, 0.05 - fast["motor_angle"], rtol=0, atol=0)
    assert fast.internal_units["setpoint_error"][0] == "rad"


def test_own_controller_in_a_batch_matches_single_runs():
    plants = [plant_preset("paper", contact_ratio=lam) for lam in (0.6, 0.8)]
    ctrls = [SetpointPD(sp, 200.0, 20.0) for sp in (0.03, 0.06)]
    batch = simulate_batch(plants, ctrls, SETTINGS)
    for i in range(2):
        single = simulate(plants[i], ctrls[i], SETTINGS)
        np.testing.assert_array_equal(batch.final_state[i], single.final_state)
    # compiled into flexarm's kernels, the step's cache went stale with flexarm's sources
    assert Path(setpoint_pd_step.stats.cache_path).is_relative_to(cache_dir())


def test_registered_by_entry_point(monkeypatch):
    ep = md.EntryPoint("setpoint-pd", f"{SetpointPD.__module__}:SetpointPD",
                       registry.GROUP)
    real = md.entry_points
    monkeypatch.setattr(registry, "entry_points",
                        lambda group=None: [ep] if group == registry.GROUP else real(group=group))
    cls = registry.controller_class("setpoint-pd")
    assert cls.__name__ == "SetpointPD"
    assert "setpoint-pd" in registry.available()
    with pytest.raises(Exception, match="valid controllers"):
        registry.controller_class("no-such-controller")


def test_for_plant_builds_the_design_controller():
    from flexarm.control.apidsmc import APIDSMC

    plant = plant_preset("paper", contact_ratio=0.7)
    assert APIDSMC.for_plant(plant, observer=False).nominal == plant
    assert registry.controller_class("pd").for_plant(plant, kp=1.0, kd=0.1).kp == 1.0


def test_builtin_names_need_no_entry_point_scan(monkeypatch):
    """A Monte Carlo names its controller once per sample: a built-in class is named without
    scanning the installed packages' entry points (which cost ≈ 10 ms a scan); a registered
    one still is found through them."""
    from flexarm.control.apidsmc import APIDSMC
    from flexarm.control.apidsmc_variants import APIDSMCNoDO

    def no_scan(group=None):
        raise AssertionError("entry points scanned")

    monkeypatch.setattr(registry, "entry_points", no_scan)
    assert registry.name_of(APIDSMC) == "apidsmc"
    assert registry.name_of(APIDSMCNoDO) == "apidsmc-no-do"
    ep = md.EntryPoint("setpoint-pd", f"{SetpointPD.__module__}:SetpointPD", registry.GROUP)
    monkeypatch.setattr(registry, "entry_points",
                        lambda group=None: [ep] if group == registry.GROUP else [])
    assert registry.name_of(SetpointPD) == "setpoint-pd"
