"""``[sensors]`` and ``[initial]`` in scenario files: loaded, written back, run (single
runs and studies), swept and sampled; ``--set X`` with ``--set X_deg`` refused as in files."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.io.scenario import (
    apply_overrides,
    load_scenario,
    run_scenario,
    scenario_from_dict,
    scenario_to_toml,
)
from flexarm.params import InitialState, SensorParams
from flexarm.sim.engine import simulate

FILE = """
name = "sensed"
[sim]
duration = 5.0
[sensors]
encoder_resolution_deg = 0.05
velocity = "difference"
torque_noise_std = 0.02
seed = 3
[initial]
motor_angle_deg = 2.0
tip_angle_deg = 2.0
"""


@pytest.fixture(scope="module")
def short_base():
    return apply_overrides(load_scenario("paper-08"), ["sim.duration=5.0"])


@pytest.fixture(scope="module")
def sensed(tmp_path_factory):
    path = tmp_path_factory.mktemp("sc") / "sensed.toml"
    path.write_text(FILE)
    return load_scenario(path)


def test_sections_load_and_round_trip(sensed):
    assert sensed.sensors == SensorParams(encoder_resolution=math.radians(0.05),
                                          velocity="difference", torque_noise_std=0.02, seed=3)
    assert sensed.initial == InitialState(motor_angle=math.radians(2.0),
                                          tip_angle=math.radians(2.0))
    text = scenario_to_toml(sensed)
    assert "[sensors]" in text and "[initial]" in text
    assert scenario_from_dict(tomllib.loads(text)) == sensed
    # defaults: the paper's ideal sensing, at rest at zero
    paper = load_scenario("paper-08")
    assert paper.sensors == SensorParams() and paper.initial == InitialState()


def test_a_scenario_run_uses_its_sensors_and_initial_state(sensed):
    r = run_scenario(sensed)
    assert r.sensors == sensed.sensors
    assert r["motor_angle"][0] == math.radians(2.0)
    direct = simulate(sensed.plant, sensed.controller, sensed.sim, sensors=sensed.sensors,
                      initial=sensed.initial)
    np.testing.assert_array_equal(r["contact_force"], direct["contact_force"])
    ideal = simulate(sensed.plant, sensed.controller, sensed.sim)
    assert not np.array_equal(r["contact_force"], ideal["contact_force"])


@pytest.mark.parametrize("key", ["sensors.encoder_resolution_deg=0.1",
                                 "sensors.torque_noise_std=0.05", "initial.motor_rate=0.2"])
def test_set_reaches_the_sections(key):
    s = apply_overrides(load_scenario("paper-08"), [key])
    path, value = key.split("=")
    section, field = path.split(".")
    want = math.radians(float(value)) if field.endswith("_deg") else float(value)
    assert getattr(getattr(s, section), field.removesuffix("_deg")) == want


def test_sweep_and_mc_over_sensors_and_initial_equal_single_runs(short_base):
    from flexarm.studies.montecarlo import mc_plan
    from flexarm.studies.runner import run_plan
    from flexarm.studies.sweep import sweep_plan

    from flexarm.io.perturber import perturb
    from flexarm.io.scenario import scenario_metrics

    plan = sweep_plan(short_base, ["sensors.encoder_resolution_deg=0,0.2",
                                   "initial.motor_angle_deg=0,3"])
    table = run_plan(plan).table
    mc = run_plan(mc_plan(short_base, ["sensors.torque_noise_std=uniform(0.0,0.1)"],
                          samples=2, seed=1)).table
    for plan_, t in ((plan, table), (mc_plan(short_base, [
            "sensors.torque_noise_std=uniform(0.0,0.1)"], samples=2, seed=1), mc)):
        e_p = t["e_p_deg"].to_numpy()
        assert len(set(e_p)) == len(e_p)  # every variant is a different run
        for v, got in zip(plan_.variants, e_p, strict=True):
            s = perturb(short_base, v.overrides) if v.overrides else short_base
            assert got == scenario_metrics(s, run_scenario(s)).e_p_deg, v.overrides


@pytest.mark.parametrize("keys", [
    ("plant.environment.surface_angle=0.4", "plant.environment.surface_angle_deg=20"),
    ("initial.motor_angle_deg=1", "initial.motor_angle=0.01"),
    ("design.environment.surface_angle_deg=20", "plant.environment.surface_angle=0.3"),
])
def test_set_with_both_units_is_refused_as_in_a_file(keys):
    base = load_scenario("paper-08")
    with pytest.raises(ParameterError, match="not both"):
        apply_overrides(base, list(keys))
    # the same pair in a file is refused too (the first key's section, both keys)
    table: dict = {"name": "x"}
    for k in keys:
        path, value = k.split("=")
        parts = path.split(".")
        if parts[0] == "design":
            parts[0] = "plant"
        node = table
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = float(value)
    with pytest.raises(ParameterError, match="not both"):
        scenario_from_dict(table)
    # one unit at a time is fine, the last value of a key wins
    apply_overrides(base, [keys[1]])
