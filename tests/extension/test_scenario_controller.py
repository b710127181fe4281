"""A registered controller — built in or from another package — is a scenario's
``[controller] kind``: in files, ``--set`` and the round trip of ``flexarm show``."""

import importlib.metadata as md

import numpy as np
import pytest

from flexarm.control import registry
from flexarm.errors import ParameterError
from flexarm.io.scenario import (
    apply_overrides,
    load_scenario,
    run_scenario,
    scenario_from_dict,
    scenario_to_toml,
)

from .my_controller import SetpointPD

FILE = """
name = "own-pd"
[controller]
kind = "setpoint-pd"
setpoint = 0.04
kp = 200.0
kd = 20.0
[sim]
duration = 1.0
[metrics]
t_c = 0.3
t_p = 0.5
"""


@pytest.fixture
def registered(monkeypatch):
    ep = md.EntryPoint("setpoint-pd", f"{SetpointPD.__module__}:SetpointPD", registry.GROUP)
    real = md.entry_points
    monkeypatch.setattr(registry, "entry_points",
                        lambda group=None: [ep] if group == registry.GROUP else real(group=group))


def test_user_controller_from_a_scenario_file(tmp_path, registered):
    path = tmp_path / "own.toml"
    path.write_text(FILE)
    s = load_scenario(str(path))
    assert isinstance(s.controller, SetpointPD) and s.controller_kind == "setpoint-pd"
    assert s.nominal == s.plant  # no model of its own: designed on the plant
    r = run_scenario(s).raise_for_status()
    assert abs(r["motor_angle"][-1] - 0.04) < 2e-3
    text = scenario_to_toml(s)
    assert 'kind = "setpoint-pd"' in text
    again = tmp_path / "again.toml"
    again.write_text(text)
    r2 = run_scenario(load_scenario(str(again)))
    np.testing.assert_array_equal(r["motor_angle"], r2["motor_angle"])


def test_kind_by_set_takes_the_new_controllers_defaults(registered):
    s = load_scenario("paper-08")
    assert s.controller_kind == "apidsmc"
    pd = apply_overrides(s, ["controller.kind=pd", "controller.kp=150.0",
                             "controller.kd=15.0"])
    assert pd.controller_kind == "pd" and pd.controller.kp == 150.0
    back = apply_overrides(pd, ["controller.kind=apidsmc"])
    assert back.controller == s.controller


def test_unknown_kind_is_one_clear_error():
    with pytest.raises(ParameterError, match=r"controller kind = 'nope'.*valid controllers"):
        scenario_from_dict({"name": "x", "controller": {"kind": "nope"}})


def test_bad_field_of_a_plain_controller_is_reported(registered):
    with pytest.raises(ParameterError, match="SetpointPD"):
        scenario_from_dict({"name": "x", "controller": {"kind": "setpoint-pd", "gain": 1.0}})
