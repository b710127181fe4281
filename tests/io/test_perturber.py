"""The studies' fast perturbation (flexarm.io.perturber) is flexarm.io.perturber.perturb, bit for
bit: same scenarios, same kernel vectors, same error for an invalid sample."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.io.perturber import perturb
from flexarm.io.perturber import Perturber, _float_literal
from flexarm.io.resolve import _parse_literal
from flexarm.io.scenario import load_scenario, scenario_from_dict
from flexarm.plant.model import plant_vector
from flexarm.studies.montecarlo import mc_plan

DISTS = ["plant.link.tip_mass=rel(5%)", "plant.motor.inertia=rel(5%)",
         "plant.motor.viscous_friction=rel(5%)"]


def _generic(base, overrides):
    try:
        return perturb(base, overrides), None
    except ParameterError as exc:
        return None, str(exc)


def _fast(perturber, overrides):
    try:
        return perturber(overrides), None
    except ParameterError as exc:
        return None, str(exc)


def _same(a, b) -> None:
    """Equal scenarios, and the kernel sees the same bits."""
    assert a == b
    assert a.model_dump() == b.model_dump()
    assert a.controller.nominal == b.controller.nominal
    pa, pb = plant_vector(a.plant), plant_vector(b.plant)
    assert pa.tobytes() == pb.tobytes()
    ca = np.asarray(a.controller.parameter_vector(a.plant, a.sim), float)
    cb = np.asarray(b.controller.parameter_vector(b.plant, b.sim), float)
    assert ca.tobytes() == cb.tobytes()


@pytest.mark.parametrize("name", ["paper-08", "paper-07-no-do"])
def test_a_batch_of_mc_samples_is_the_generic_perturbation_bit_for_bit(name):
    base = load_scenario(name)
    plan = mc_plan(base, DISTS, samples=40, seed=3)
    perturber = Perturber(base)
    for v in plan.variants:
        (a, ea), (b, eb) = _generic(base, v.overrides), _fast(perturber, v.overrides)
        assert ea is None and eb is None
        _same(a, b)
        # the true plant moved, the controller kept the base's model
        assert b.plant.link.tip_mass == v.params["plant.link.tip_mass"]
        assert b.controller == base.controller


def test_the_base_with_a_stated_mismatch_keeps_it():
    base = scenario_from_dict({"name": "mm", "nominal": {"motor": {"inertia": 0.005}}})
    perturber = Perturber(base)
    for ov in (["plant.motor.inertia=0.0041"], ["plant.link.tip_mass=2.3",
                                                 "plant.friction.coulomb_torque=0.01"]):
        a, b = perturb(base, ov), perturber(ov)
        _same(a, b)
        assert b.controller.nominal.motor.inertia == 0.005


@pytest.mark.parametrize("overrides", [
    ["plant.link.tip_mass=-1.0"],                         # out of its range
    ["plant.motor.inertia=0.004", "plant.link.tip_mass=0.0"],
    ["plant.environment.damping=-3.0"],
    ["plant.link.tip_mass=nan"],
    ["plant.link.tip_mass=true"],                         # not a number: generic path
    ["plant.link.no_such_field=1.0"],                     # unknown key: generic path
    ["plant.environment.surface_angle=0.0"],              # the arm would start on it
])
def test_an_invalid_sample_fails_with_the_generic_message(overrides):
    base = load_scenario("paper-08")
    (a, ea), (b, eb) = _generic(base, overrides), _fast(Perturber(base), overrides)
    assert a is None and b is None
    assert ea == eb
    assert overrides[-1].split("=")[0].removeprefix("plant.") in eb or "plant" in eb


@pytest.mark.parametrize("overrides", [
    ["plant.environment.contact_ratio=0.55"],             # the model follows λ: generic
    ["design.motor.inertia=0.0041"],
    ["nominal.motor.inertia=0.0041"],
    ["plant.environment.surface_angle_deg=12.0"],
    ["controller.desired_force=12.0"],
    ["plant.link.tip_mass=2"],                            # an integer literal
])
def test_other_keys_give_the_generic_result(overrides):
    base = load_scenario("paper-08")
    _same(perturb(base, overrides), Perturber(base)(overrides))


def test_plant_numbers_skip_the_generic_path(monkeypatch):
    """The point of it: after the base is rebuilt once, samples never revalidate it whole."""
    import flexarm.io.perturber as mod

    base = load_scenario("paper-08")
    plan = mc_plan(base, DISTS, samples=20, seed=1)  # (it checks its bases generically)
    calls = []
    monkeypatch.setattr(mod, "perturb", lambda s, ov: calls.append(list(ov)) or perturb(s, ov))
    perturber = Perturber(base)
    for v in plan.variants:
        perturber(v.overrides)
    assert calls == [[]]
    with pytest.raises(ParameterError, match="tip_mass"):
        perturber(["plant.link.tip_mass=-1.0"])
    assert calls[-1] == ["plant.link.tip_mass=-1.0"]


@pytest.mark.parametrize("raw", ["2.504398522516828", "-0.0", "0.0", "+1.5", "1e5", "1E-3",
                                 "1.5e+300", "3.0e-320", "0.1", "7", "01.5", "1.", ".5",
                                 "1_0.5", "inf", "nan", "1e", "0x1f", "true", "abc"])
def test_a_value_reads_as_toml_reads_it(raw):
    def read(f):
        try:
            v = f(raw, "k=" + raw)
        except ParameterError as exc:
            return "error", str(exc)
        return type(v), repr(v)
    assert read(_float_literal) == read(_parse_literal)
