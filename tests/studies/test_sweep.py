"""Sweeps: grid and one-at-a-time plans over scenario keys, relative values, errors."""

from __future__ import annotations

import pytest

from flexarm.errors import ParameterError
from flexarm.studies.runner import run_plan
from flexarm.studies.sweep import base_value, parse_axis, sweep_plan


def test_grid_is_the_full_product_with_the_first_axis_slowest(short_base):
    plan = sweep_plan(short_base, ["plant.link.tip_mass=-50%,0%,+50%",
                                   "controller.observer=true,false"])
    assert len(plan.variants) == 6
    m = short_base.plant.link.tip_mass
    got = [(v.params["plant.link.tip_mass"], v.params["controller.observer"])
           for v in plan.variants]
    assert got == [(0.5 * m, True), (0.5 * m, False), (m, True), (m, False),
                   (1.5 * m, True), (1.5 * m, False)]


def test_one_at_a_time_runs_base_then_each_axis_alone(short_base):
    plan = sweep_plan(short_base, ["plant.motor.inertia=lin(0.15,0.2,3)",
                                   "controller.desired_force=15,25"], mode="oat")
    assert len(plan.variants) == 1 + 3 + 2
    assert plan.variants[0].overrides == ()
    j = short_base.plant.motor.inertia
    for v in plan.variants[1:4]:
        assert v.params["controller.desired_force"] == short_base.controller.desired_force
        assert [o.split("=")[0] for o in v.overrides] == ["plant.motor.inertia"]
    assert plan.variants[1].params["plant.motor.inertia"] == 0.15
    assert plan.variants[4].params["plant.motor.inertia"] == j


def test_sweep_changes_the_plant_and_keeps_the_controller_nominal(short_base):
    plan = sweep_plan(short_base, ["plant.link.tip_mass=+50%"])
    table = run_plan(plan).table
    assert table["status"].tolist() == ["completed"]
    from flexarm.io.perturber import perturb

    s = perturb(short_base, plan.variants[0].overrides)
    assert s.plant.link.tip_mass == pytest.approx(1.5 * short_base.plant.link.tip_mass)
    assert s.controller.nominal == short_base.controller.nominal


def test_degrees_and_base_values(short_base):
    assert base_value(short_base, "plant.environment.surface_angle_deg") == pytest.approx(25.0)
    assert base_value(short_base, "nominal.link.tip_mass") == short_base.nominal.link.tip_mass
    ax = parse_axis("plant.environment.surface_angle_deg=24,26", short_base)
    assert ax.values == (24, 26)


@pytest.mark.parametrize("axis, match", [
    ("plant.link.tip_mas=1,2", "unknown key 'tip_mas'"),
    ("plant.link=1", "is a table"),
    ("plant.link.tip_mass", "expected key.path=v1,v2"),
    ("controller.feedforward=+10%", "is not a number"),
    ("plant.link.tip_mass=lin(1,2,0)", "1 ≤ n"),
    ("sim.bogus=1", "unknown key 'bogus'"),
])
def test_bad_axes_are_named(short_base, axis, match):
    with pytest.raises(ParameterError, match=match):
        sweep_plan(short_base, [axis])


def test_values_out_of_range_are_invalid_rows_not_a_crash(short_base):
    plan = sweep_plan(short_base, ["plant.link.tip_mass=-1.0,2.5"])
    table = run_plan(plan).table
    assert table["status"].tolist() == ["invalid", "completed"]
    assert "tip_mass" in table["message"][0] and "-1.0" in table["message"][0]
