"""One meaning for the controller's model: a scenario edit changes the plant and the
controller's model together; a [nominal] key states a mismatch; studies perturb the plant."""

from __future__ import annotations

import math
import tomllib

import pytest

from flexarm.errors import ParameterError
from flexarm.io.design import nominal_differences
from flexarm.io.perturber import perturb
from flexarm.io.scenario import (
    apply_overrides,
    load_scenario,
    run_scenario,
    scenario_from_dict,
    scenario_metrics,
    scenario_to_toml,
)

#: the issue's scenario: λ = 0.6, F_d = 15 N, surface at 20°, no [nominal] edit
EDITED = {"name": "edited", "plant": {"environment": {"contact_ratio": 0.6,
                                                      "surface_angle_deg": 20.0}},
          "controller": {"desired_force": 15.0}}
HAND = {**EDITED, "name": "hand",
        "nominal": {"environment": {"contact_ratio": 0.6, "surface_angle_deg": 20.0}}}


def test_plant_edit_in_a_file_changes_the_controllers_model_too():
    s = scenario_from_dict(EDITED)
    assert s.controller.nominal == s.plant
    assert s.controller.nominal.environment.surface_angle == math.radians(20.0)
    assert nominal_differences(s) == []
    assert scenario_from_dict(HAND).controller == s.controller


def test_issue_scenario_regulates_like_the_hand_edited_nominal():
    """Before: 27.98 N at t_f (+87 %) with λ̂ stuck at its 0.2 bound; the hand edit 15.53 N."""
    s = scenario_from_dict(EDITED)
    m = scenario_metrics(s, run_scenario(s))
    assert m.status == "completed"
    assert m.force_final_N == pytest.approx(15.53, abs=0.02)                # 15.526 N
    assert m.lambda_hat_final == pytest.approx(0.600, abs=0.002)            # 0.60002
    hand = scenario_from_dict(HAND)
    assert scenario_metrics(hand, run_scenario(hand)) == m


def test_a_nominal_key_is_a_stated_mismatch_that_survives_plant_edits():
    s = scenario_from_dict({**EDITED, "nominal": {"motor": {"viscous_friction": 0.05}}})
    assert s.controller.nominal.motor.viscous_friction == 0.05
    assert s.controller.nominal.environment == s.plant.environment
    t = apply_overrides(s, ["plant.motor.viscous_friction=0.07",
                            "plant.environment.surface_angle_deg=22"])
    assert t.plant.motor.viscous_friction == 0.07
    assert t.controller.nominal.motor.viscous_friction == 0.05      # stated: kept
    assert t.controller.nominal.environment.surface_angle == math.radians(22)  # followed
    assert nominal_differences(t) == ["nominal.motor.viscous_friction = 0.05 (plant: 0.07)"]


def test_set_of_the_plant_follows_but_a_study_perturbs_the_plant_only():
    base = load_scenario("paper-08")
    edit = apply_overrides(base, ["plant.environment.surface_angle_deg=20"])
    assert edit.controller.nominal.environment.surface_angle == math.radians(20)
    study = perturb(base, ["plant.environment.surface_angle_deg=20"])
    assert study.plant.environment.surface_angle == math.radians(20)
    assert study.controller.nominal == base.controller.nominal
    both = perturb(base, ["design.environment.surface_angle_deg=20"])
    assert both.controller.nominal == both.plant == edit.plant
    assert apply_overrides(base, ["design.environment.surface_angle_deg=20"]) == edit
    # λ is never part of the controller's model: it follows the plant in a study too
    lam = perturb(base, ["plant.environment.contact_ratio=0.6"])
    assert lam.controller.nominal.environment.contact_ratio == 0.6


def test_show_marks_every_nominal_value_that_differs_and_loads_back():
    s = apply_overrides(load_scenario("paper-08"), ["nominal.motor.viscous_friction=0.05",
                                                    "nominal.environment.surface_angle_deg=22"])
    text = scenario_to_toml(s)
    assert "viscous_friction = 0.05  # differs from the plant: 0.0596" in text
    assert "# 22 deg; differs from the plant: 25 deg" in text
    assert "contact_ratio" not in text.split("[nominal")[1].split("[controller]")[0]
    assert scenario_from_dict(tomllib.loads(text)) == s
    plain = scenario_to_toml(load_scenario("paper-08"))
    assert "(a mismatch on purpose): none\n[nominal]\n" in plain


@pytest.mark.parametrize("data", [
    {"name": "x", "nominal": {"environment": {"contact_ratio": 0.5}}},
])
def test_the_nominal_contact_ratio_is_not_offered(data):
    with pytest.raises(ParameterError, match="never reads the nominal contact ratio"):
        scenario_from_dict(data)
    with pytest.raises(ParameterError, match=r"nominal\.environment\.contact_ratio = 0\.5"):
        apply_overrides(load_scenario("paper-08"), ["nominal.environment.contact_ratio=0.5"])
    # naming it with the plant's value (an older resolved file) is accepted
    ok = {"name": "x", "nominal": {"environment": {"contact_ratio": 0.8}}}
    assert scenario_from_dict(ok).controller.nominal.environment.contact_ratio == 0.8
