"""A link model defined outside the package (:mod:`.rigid_spring_link`, a rigid link on the
paper's spring–damper surface) registered by entry point (group ``flexarm.link_models``)
runs through ``simulate``, the Python loop, the checking path, both batch kernels and a
scenario file (from Python and with ``flexarm run``), with no flexarm file edited; its
numbers are checked against the closed form of its ODE."""

import importlib.metadata as md
import json
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import flexarm
from flexarm.control.pd import HoldVoltage
from flexarm.errors import ParameterError
from flexarm.io.scenario import load_scenario, run_scenario, scenario_from_dict
from flexarm.params import InitialState, PlantParams, SimSettings, plant_preset
from flexarm.plant import registry
from flexarm.plant.model import model_of, plant_vector
from flexarm.sim._online_metrics import metrics_from_accumulator
from flexarm.sim.batch import simulate_batch

from . import rigid_spring_link as rigid

NAME = rigid.NAME
MODULE = rigid.__name__
HERE = Path(__file__).resolve().parent
PACKAGE = Path(flexarm.__file__).resolve().parent
U = 2.0  # the held voltage [V]
SETTINGS = SimSettings(duration=1.0, substeps=20)


def _register(monkeypatch, *eps):
    real = md.entry_points
    eps = [md.EntryPoint(NAME, MODULE, registry.GROUP), *eps]
    monkeypatch.setattr(registry, "entry_points",
                        lambda group=None: eps if group == registry.GROUP else real(group=group))


@pytest.fixture
def registered(monkeypatch):
    _register(monkeypatch)


def _plant(lam=0.8) -> PlantParams:
    base = plant_preset("paper", contact_ratio=lam, link_model=NAME)
    return base.replace(friction={"coulomb_torque": 0.0})


def _initial(plant, gap=0.02) -> InitialState:
    a = plant.environment.surface_angle - gap
    return InitialState(motor_angle=a, tip_angle=a)


# --------------------------------------------------------------------------- the check
def closed_form(plant: PlantParams, u: float, theta0: float, t: np.ndarray):
    """θ(t), θ̇(t), F_e(t) and the contact time of the rigid link from rest at θ0 < θe
    under the held voltage u, written from the physics (not from the model's code): free,
    I θ̈ = K n u − v n² θ̇; in contact (at θ = θe, the surface at rest), the damped
    oscillator I θ̈ + (v n² + v_e λ²l²) θ̇ + k_e λ²l² (θ − θe) = K n u."""
    mo, li, en = plant.motor, plant.link, plant.environment
    n, l, lam = mo.gear_ratio, li.length, en.contact_ratio
    inertia = mo.inertia * n * n + li.tip_mass * l * l
    drive = mo.torque_constant * n * u
    b = mo.viscous_friction * n * n
    the = en.surface_angle

    def free(s):
        e = np.exp(-b * s / inertia)
        return (theta0 + drive / b * (s - inertia / b * (1.0 - e)), drive / b * (1.0 - e))

    tc = brentq(lambda s: free(s)[0] - the, 0.0, 10.0, xtol=1e-15, rtol=1e-15)
    rate_c = free(tc)[1]
    ll = lam * l
    k = en.stiffness * ll * ll
    c = b + en.damping * ll * ll
    r1, r2 = np.roots([inertia, c, k]).astype(complex)
    rest = the + drive / k
    a2 = (rate_c - r1 * (the - rest)) / (r2 - r1)
    a1 = (the - rest) - a2
    s = np.maximum(t - tc, 0.0)
    th_c = (rest + a1 * np.exp(r1 * s) + a2 * np.exp(r2 * s)).real
    dth_c = (r1 * a1 * np.exp(r1 * s) + r2 * a2 * np.exp(r2 * s)).real
    th_f, dth_f = free(t)
    on = t >= tc
    th = np.where(on, th_c, th_f)
    dth = np.where(on, dth_c, dth_f)
    fe = np.where(on, en.stiffness * ll * (th - the) + en.damping * ll * dth, 0.0)
    return th, dth, fe, tc


def closed_form_error(result, plant, u=U) -> float:
    """The largest deviation of a run from :func:`closed_form`, relative to each signal's
    range (angle, rate, force), and of its contact time."""
    t = result["time"]
    th, dth, fe, tc = closed_form(plant, u, float(result["motor_angle"][0]), t)
    contacts = [e.time for e in result.events if e.kind == "contact"]
    errs = [abs(contacts[0] - tc) / SETTINGS.duration if contacts else 1.0]
    ll = plant.environment.contact_ratio * plant.link.length
    for name, ref in (("motor_angle", th - th[0]), ("motor_rate", dth),
                      ("contact_force", fe), ("coupling_torque", ll * fe)):
        got = result[name] - (th[0] if name == "motor_angle" else 0.0)
        errs.append(float(np.max(np.abs(got - ref)) / np.ptp(ref)))
    return max(errs)


def test_closed_form_of_the_rigid_link(registered):
    """simulate (the compiled kernel) against the closed form, and the check is sensitive:
    a one-per-cent change of any coefficient of the same physics is far outside it."""
    plant = _plant()
    r = flexarm.simulate(plant, HoldVoltage(voltage=U), SETTINGS,
                         initial=_initial(plant)).raise_for_status()
    assert [e.kind for e in r.events] == ["contact"]  # pressed once, never separates
    assert r["contact_force"].min() >= 0.0 and r["contact_force"][-1] > 10.0
    assert np.array_equal(r["tip_angle"], r["motor_angle"])
    assert closed_form_error(r, plant) < 1e-8
    for section, field in (("motor", "inertia"), ("motor", "viscous_friction"),
                           ("motor", "torque_constant"), ("motor", "gear_ratio"),
                           ("link", "tip_mass"), ("link", "length"),
                           ("environment", "stiffness"), ("environment", "damping"),
                           ("environment", "contact_ratio")):
        group = getattr(plant, section).model_dump()
        group[field] *= 1.01
        assert closed_form_error(r, plant.replace(**{section: group})) > 1e-5, field


def _mutant(tmp_path, monkeypatch):
    """A copy of the test model with one coefficient changed (the surface stiffness in the
    interval constants ×1.01), registered under its own name and kind code."""
    text = (HERE / "rigid_spring_link.py").read_text()
    edits = {"p[P_KE] * ll,": "1.01 * p[P_KE] * ll,", f'NAME = "{NAME}"': 'NAME = "mutant"',
             "KIND = 4711": "KIND = 4712"}
    for old, new in edits.items():
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    (tmp_path / "rigid_spring_mutant.py").write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    _register(monkeypatch, md.EntryPoint("mutant", "rigid_spring_mutant", registry.GROUP))


def test_the_check_fails_a_model_with_one_coefficient_changed(tmp_path, monkeypatch):
    _mutant(tmp_path, monkeypatch)
    plant = _plant().replace(link_model="mutant")
    r = flexarm.simulate(plant, HoldVoltage(voltage=U), SETTINGS, initial=_initial(plant),
                         method="python").raise_for_status()
    assert closed_form_error(r, plant) > 1e-5


# --------------------------------------------------------------------------- the paths
def test_python_loop_and_checking_path(registered):
    plant = _plant()
    ctrl, ini = HoldVoltage(voltage=U), _initial(plant)
    fast = flexarm.simulate(plant, ctrl, SETTINGS, initial=ini)
    loop = flexarm.simulate(plant, ctrl, SETTINGS, initial=ini, method="python")
    for name in ("motor_angle", "motor_rate", "contact_force", "coupling_torque", "contact"):
        np.testing.assert_array_equal(loop[name], fast[name])
    check = flexarm.simulate(plant, ctrl, SETTINGS, initial=ini, method="checking")
    assert check.status == "completed"
    assert closed_form_error(check, plant) < 1e-8
    np.testing.assert_allclose(check["motor_angle"], fast["motor_angle"], rtol=0, atol=1e-9)
    assert abs(check.events[0].time - fast.events[0].time) < 1e-9


def test_both_batch_kernels_match_single_runs(registered):
    plants = [_plant(lam) for lam in (0.6, 0.8, 1.0)]  # λ = 1: contact at the tip
    ctrls = [HoldVoltage(voltage=v) for v in (1.0, 2.0, 3.0)]
    inis = [_initial(pl) for pl in plants]
    single = [flexarm.simulate(pl, c, SETTINGS, initial=i)
              for pl, c, i in zip(plants, ctrls, inis, strict=True)]
    T = SETTINGS.sample_time
    for kernel in ("reference", "lockstep"):
        batch = simulate_batch(plants, ctrls, SETTINGS, initials=inis, kernel=kernel)
        assert list(batch.status) == ["completed"] * 3
        for i, s in enumerate(single):
            assert closed_form_error(s, plants[i], ctrls[i].voltage) < 1e-8
            np.testing.assert_array_equal(batch.final_state[i], s.final_state)
            for name, value in metrics_from_accumulator(s.kernel_metrics,
                                                        s.kernel_metric_config, T).items():
                np.testing.assert_array_equal(batch.metrics[name][i], value,
                                              err_msg=f"{kernel}: {name}")


# --------------------------------------------------------------------------- registry
def test_registered_name_is_a_link_model(registered):
    plant = _plant()
    assert plant.link_model == NAME and NAME in registry.available()
    p = plant_vector(plant)
    assert p[0] == rigid.KIND and model_of(p) is rigid
    assert registry.model_of_kind(rigid.KIND) is rigid


def test_unregistered_name_is_one_clear_error():
    with pytest.raises(ParameterError, match=r"link_model = 'ext-nowhere': valid link models "
                       r"are \[.*'beam'.*'lumped'.*\].*flexarm\.link_models"):
        plant_preset("paper").replace(link_model="ext-nowhere")
    with pytest.raises(ParameterError, match=r"plant\.link_model = 'ext-nowhere': valid link "
                       r"models are .*'lumped'\] \(others register .*\) \(the link"):
        scenario_from_dict({"name": "x", "plant": {"link_model": "ext-nowhere"}})


def _fake(monkeypatch, name, kind, declared=None):
    mod = types.ModuleType(f"fake_{name.replace('-', '_')}")
    mod.NAME, mod.KIND = declared or name, kind
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    return md.EntryPoint(name, mod.__name__, registry.GROUP)


@pytest.mark.parametrize(("kind", "declared", "message"), [
    (4711, None, r"KIND = 4711, the code of link model 'ext-rigid-spring'"),
    (2, None, r"KIND = 2 must be an integer ≥ 100"),
    (150.5, None, r"KIND = 150.5 must be an integer"),
    (151, "other", r"NAME = 'other' must be the name it is registered under"),
])
def test_kind_codes_are_checked_at_registration(monkeypatch, kind, declared, message):
    _register(monkeypatch, _fake(monkeypatch, "ext-bad", kind, declared))
    with pytest.raises(ParameterError, match=message):
        registry.model_named("ext-bad")


def test_no_package_file_names_the_model():
    """The model reaches flexarm only through its entry point: no file of the package
    names its module or its registered name."""
    stem = MODULE.rsplit(".", 1)[-1]
    named = [str(f) for f in PACKAGE.rglob("*") if f.is_file() and "__pycache__" not in f.parts
             and (stem.encode() in f.read_bytes() or NAME.encode() in f.read_bytes())]
    assert not named


# --------------------------------------------------------------------------- scenarios
SCENARIO = f"""
name = "own-link"
[plant]
link_model = "{NAME}"
[plant.friction]
coulomb_torque = 0.0
[initial]
motor_angle = 0.41
tip_angle = 0.41
[controller]
kind = "hold"
voltage = {U}
[sim]
duration = 1.0
substeps = 20
[metrics]
t_c = 0.3
t_p = 0.5
"""


#: the same arm pressed on the surface by a force controller (``flexarm run`` reports the
#: force metrics, which need a desired force)
FORCE_SCENARIO = SCENARIO.split("[initial]")[0] + """
[controller]
kind = "explicit-force"
desired_force = 5.0
[sim]
duration = 5.0
[metrics]
t_c = 3.0
t_p = 4.5
"""


def _scenario_file(tmp_path, text=SCENARIO) -> Path:
    path = tmp_path / "own.toml"
    path.write_text(text)
    return path


def test_scenario_file_from_python(tmp_path, registered):
    s = load_scenario(str(_scenario_file(tmp_path)))
    assert s.plant.link_model == NAME
    r = run_scenario(s).raise_for_status()
    assert closed_form_error(r, s.plant) < 1e-8


def _site(tmp_path) -> Path:
    """A package 'ownlink' installed by its dist-info on a PYTHONPATH entry: it registers
    the test model (imported as MODULE from the directory above this one)."""
    site = tmp_path / "site"
    info = site / "ownlink-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ownlink\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{registry.GROUP}]\n{NAME} = {MODULE}\n")
    return site


def test_scenario_file_with_the_cli(tmp_path, registered):
    """``flexarm run`` in a process of its own, which knows the model only from the
    installed package's entry point: the record flexarm.run gives in this one."""
    path = _scenario_file(tmp_path, FORCE_SCENARIO)
    here = flexarm.run(str(path), raise_on_failure=True)
    assert here.scenario.plant.link_model == NAME
    root = Path(rigid.__file__).resolve().parents[MODULE.count(".")]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(_site(tmp_path)), str(root)]),
           "COLUMNS": "200"}
    out = subprocess.run([sys.executable, "-m", "flexarm", "run", str(path), "--json"],
                         env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    there = json.loads(out.stdout)
    assert there["message"].startswith("completed") and there["scenario"] == "own-link"
    assert there["verdict"]["passed"] and abs(there["force_final_N"] - 5.0) < 1e-3
    assert there.keys() == here.metrics.keys()
    np.testing.assert_equal(there, json.loads(json.dumps(here.metrics)))


def test_the_paper_controller_designs_on_the_lumped_model_of_an_outside_plant(registered):
    """A scenario's APIDSMC (the default controller) believes in the lumped link of the
    plant's numbers whatever the plant's link model, as for the beam; a [nominal] that
    names the outside model itself is refused."""
    s = scenario_from_dict({"name": "x", "plant": {"link_model": NAME}})
    assert s.plant.link_model == NAME and s.controller.nominal.link_model == "lumped"
    assert s.controller.nominal.link == s.plant.link
    with pytest.raises(ParameterError, match=rf"nominal\.link_model = '{NAME}'"):
        scenario_from_dict({"name": "x", "plant": {"link_model": NAME},
                            "nominal": {"link_model": NAME}})


def test_a_lane_form_names_an_inner_model_by_public_names(registered):
    """The controller contract's LaneForm.advance needs no private module: advance_of gives
    the compiled advance of a link model by its registered name — the very instance the
    shipped APIDSMC's lane form and the plant's own paths run."""
    from flexarm.control.apidsmc import apidsmc_step_lanes
    from flexarm.plant.model import advance_of, compiled

    assert advance_of("lumped") is apidsmc_step_lanes.advance
    plant = _plant()
    assert advance_of(NAME) is compiled(plant_vector(plant))
    assert advance_of(NAME).NX == rigid.NX
    with pytest.raises(ParameterError, match=r"advance_of\('beam'\).*give nx"):
        advance_of("beam")
