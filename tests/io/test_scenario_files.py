"""Scenario files: validation that names key, value, range and line; degrees; exact round trips."""

from __future__ import annotations

import math
import tomllib

import pytest

from flexarm.errors import ParameterError
from flexarm.io.scenario import (
    apply_overrides,
    key_lines,
    list_scenarios,
    load_scenario,
    scenario_from_dict,
    scenario_to_toml,
)


@pytest.mark.parametrize("name", list_scenarios())
def test_show_output_loads_back_identical(name, tmp_path):
    s = load_scenario(name)
    text = scenario_to_toml(s)
    assert scenario_from_dict(tomllib.loads(text)) == s
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    assert load_scenario(path) == s
    assert scenario_to_toml(load_scenario(path)) == text  # a fixed point


def test_shipped_scenarios_are_the_paper_runs():
    names = set(list_scenarios())
    assert {"paper-08", "paper-07", "paper-08-no-do", "paper-07-no-do"} <= names
    s = load_scenario("paper-07-no-do")
    assert s.plant.environment.contact_ratio == 0.7 and s.controller.observer is False
    assert s.sim.duration == 10.0 and (s.metrics.t_c, s.metrics.t_p) == (3.0, 4.5)


def test_degrees_are_converted_once_at_load():
    s = scenario_from_dict({"name": "d", "plant": {"environment": {"surface_angle_deg": 20.0}},
                            "controller": {"impedance_angle_deg": 30.0}})
    assert s.plant.environment.surface_angle == math.radians(20.0)
    assert s.controller.impedance_angle == math.radians(30.0)
    with pytest.raises(ParameterError, match="not both"):
        scenario_from_dict({"name": "d", "plant": {"environment": {
            "surface_angle_deg": 20.0, "surface_angle": 0.3}}})
    with pytest.raises(ParameterError, match="only for angle fields"):
        scenario_from_dict({"name": "d", "plant": {"link": {"length_deg": 1.0}}})


def _error(tmp_path, text: str) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(str(path))
    return message


def test_unknown_key_names_path_value_and_line(tmp_path):
    msg = _error(tmp_path, 'name = "x"\n\n[plant.link]\nlength = 0.9\nlenght = 0.8\n')
    assert "line 5: plant.link.lenght: unknown key (value 0.8)" in msg


def test_out_of_range_names_value_range_and_line(tmp_path):
    msg = _error(tmp_path, 'name = "x"\n[plant.environment]\ncontact_ratio = 1.2\n')
    assert "line 3: plant.environment.contact_ratio = 1.2" in msg
    assert "valid range 0 < contact_ratio ≤ 1" in msg


def test_non_finite_is_rejected_with_its_line(tmp_path):
    msg = _error(tmp_path, 'name = "x"\n[sim]\nsample_time = 0.001\nduration = inf\n')
    assert "line 4: sim.duration = inf: must be a finite number" in msg
    msg = _error(tmp_path, 'name = "x"\n[plant.environment]\nsurface_angle_deg = nan\n')
    assert "line 3: plant.environment.surface_angle_deg = nan" in msg


def test_wrong_type_and_dotted_keys(tmp_path):
    msg = _error(tmp_path, 'name = "x"\nsim.duration = "10"\n')
    assert "line 2: sim.duration = '10'" in msg
    msg = _error(tmp_path, 'name = "x"\n[controller]\nobserver = 1\n')
    assert "line 3: controller.observer = 1" in msg


def test_every_problem_is_reported_at_once(tmp_path):
    msg = _error(tmp_path, 'name = "x"\n[plant.environment]\ncontact_ratio = -1.0\n'
                           '[controller]\ndesired_force = -20.0\ncolour = 1\n')
    for part in ("line 3: plant.environment.contact_ratio", "line 5: controller.desired_force",
                 "line 6: controller.colour"):
        assert part in msg


def test_key_lines_scanner():
    text = ('a = 1\n# c\n[t.u]\nx = 2  # note\n"q k" = 3\ns = """\nfake = 1\n"""\n'
            "[[arr]]\ny.z = 4\n")
    lines = key_lines(text)
    assert lines[("a",)] == 1 and lines[("t", "u")] == 3 and lines[("t", "u", "x")] == 4
    assert lines[("t", "u", "q k")] == 5 and ("t", "u", "fake") not in lines
    assert lines[("arr", "y", "z")] == 10


def test_set_overrides_are_validated_like_files():
    s = load_scenario("paper-08")
    t = apply_overrides(s, ["plant.environment.surface_angle_deg=20", "sim.duration=6.0"])
    assert t.plant.environment.surface_angle == math.radians(20) and t.sim.duration == 6.0
    with pytest.raises(ParameterError, match=r"contact_ratio = 1\.2"):
        apply_overrides(s, ["plant.environment.contact_ratio=1.2"])
