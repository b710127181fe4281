"""Parameters: the paper preset's per-degree conversion (spec §1), validation, failure results."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from flexarm.control.pd import HoldVoltage, PDController
from flexarm.control.trajectory import PaperTrajectory
from flexarm.errors import ParameterError, SimulationError
from flexarm.params import (
    DEG_PER_RAD,
    PAPER_TABLE,
    EnvironmentParams,
    FrictionParams,
    InitialState,
    LinkParams,
    MotorParams,
    PlantParams,
    SimSettings,
    per_degree_to_si,
    plant_preset,
)
from flexarm.sim.engine import simulate

G = 180.0 / math.pi


# --------------------------------------------------------------------------- conversion
def test_deg_per_rad():
    assert DEG_PER_RAD == G == pytest.approx(57.29577951308232, rel=1e-15)


#: every printed number of Tables I/II and the spec defaults → its SI value (spec §1)
EXPECTED_SI = {
    # × g
    "m": 43.71e-3 * G, "J": 6.87e-5 * G, "v": 1.041e-3 * G, "c": 2.51 * G,
    "k_e": 100.0 * G, "v_e": 1.0 * G,
    # × g²
    "eta1": 6.6 * G**2, "eta2": 0.001 * G**2, "eta3": 0.5 * G**2,
    # ÷ g
    "k_st": 0.1 / G, "phi": 0.1 / G,
    # unchanged
    "l": 0.98, "xi": 0.0458, "n": 50.0, "K": 0.21, "u_sat": 10.0, "k0": 2.0, "k1": 2.5,
    "KP0": 1.0, "KI0": 1.0, "KD0": 1.0, "k_s": 0.1, "dp_dsigma": 4.5, "Gamma_c": 1.0,
    "alpha": 2e-4, "F_d": 20.0,
    # mass per length of the distributed beam (issue 6), per degree like m
    "rhoA": PAPER_TABLE["rhoA"] * G,
    # degrees → radians, suffix dropped
    "theta_e": 25.0 * math.pi / 180, "theta_d": 30.0 * math.pi / 180,
}


def test_paper_table_is_as_printed():
    assert PAPER_TABLE["m"] == 43.71e-3 and PAPER_TABLE["c"] == 2.51
    assert PAPER_TABLE["J"] == 6.87e-5 and PAPER_TABLE["v"] == 1.041e-3
    assert PAPER_TABLE["k_e"] == 100.0 and PAPER_TABLE["v_e"] == 1.0
    assert PAPER_TABLE["theta_e_deg"] == 25.0 and PAPER_TABLE["theta_d_deg"] == 30.0


def test_per_degree_to_si_pins_every_number():
    si = per_degree_to_si(PAPER_TABLE)
    assert set(si) == set(EXPECTED_SI)
    for key, value in EXPECTED_SI.items():
        assert si[key] == pytest.approx(value, rel=1e-14), key
    # the headline numbers of spec §1
    assert si["c"] == pytest.approx(143.8124, rel=1e-6)
    assert si["m"] == pytest.approx(2.504399, rel=1e-6)


def test_per_degree_to_si_does_not_mutate_its_input():
    table = dict(PAPER_TABLE)
    per_degree_to_si(table)
    assert table == PAPER_TABLE


@pytest.mark.parametrize("lam", [0.7, 0.8])
def test_paper_preset_uses_the_converted_numbers(lam):
    pl = plant_preset("paper", contact_ratio=lam)
    e = EXPECTED_SI
    assert pl.motor.inertia == pytest.approx(e["J"], rel=1e-14)
    assert pl.motor.viscous_friction == pytest.approx(e["v"], rel=1e-14)
    assert pl.motor.gear_ratio == 50.0
    assert pl.motor.torque_constant == 0.21
    assert pl.motor.saturation_voltage == 10.0
    assert pl.friction.coulomb_torque == 1.0
    assert pl.friction.law == "karnopp"
    assert pl.link.length == 0.98
    assert pl.link.tip_mass == pytest.approx(e["m"], rel=1e-14)
    assert pl.link.stiffness == pytest.approx(e["c"], rel=1e-14)
    assert pl.link.damping_ratio == 0.0458
    assert pl.link.kelvin_voigt is False and pl.link.damping_time == 0.0
    assert pl.environment.stiffness == pytest.approx(e["k_e"], rel=1e-14)
    assert pl.environment.damping == pytest.approx(e["v_e"], rel=1e-14)
    assert pl.environment.surface_angle == pytest.approx(math.radians(25.0), rel=1e-15)
    assert pl.environment.contact_ratio == lam
    assert pl.environment.contact_law == "unilateral"
    assert pl.environment.relaxation_time == pytest.approx(0.01, rel=1e-14)


def test_kelvin_voigt_time_constant():
    pl = plant_preset("paper")
    link = pl.link.replace(kelvin_voigt=True)
    m, l, c = link.tip_mass, link.length, link.stiffness
    assert link.damping_time == pytest.approx(2 * 0.0458 * math.sqrt(m * l * l / c), rel=1e-14)
    assert link.damping_time == pytest.approx(0.011846, rel=1e-4)


def test_table1_si_preset_is_the_literal_light_arm():
    pl = plant_preset("table1_si", contact_ratio=0.8)
    assert pl.link.tip_mass == 43.71e-3 and pl.link.stiffness == 2.51
    assert pl.motor.inertia == 6.87e-5 and pl.motor.viscous_friction == 1.041e-3
    assert pl.environment.stiffness == 100.0 and pl.environment.damping == 1.0
    assert pl.friction.coulomb_torque == pytest.approx(1.0 / G, rel=1e-14)
    assert pl.environment.surface_angle == pytest.approx(math.radians(25.0), rel=1e-15)


def test_unknown_preset():
    with pytest.raises(ParameterError, match="nope"):
        plant_preset("nope")


# --------------------------------------------------------------------------- validation
BASE = plant_preset("paper")


def _link(**kw):
    return BASE.link.replace(**kw)


def _env(**kw):
    return BASE.environment.replace(**kw)


BAD = [
    # (id, builder, field name in message, value repr in message)
    ("nan", lambda: _link(stiffness=float("nan")), "stiffness", "nan"),
    ("inf", lambda: _link(stiffness=float("inf")), "stiffness", "inf"),
    ("neg-inf", lambda: BASE.motor.replace(inertia=float("-inf")), "inertia", "-inf"),
    ("negative-stiffness", lambda: _link(stiffness=-1.0), "stiffness", "-1.0"),
    ("zero-mass", lambda: _link(tip_mass=0.0), "tip_mass", "0.0"),
    ("negative-coulomb", lambda: BASE.friction.replace(coulomb_torque=-0.5), "coulomb_torque",
     "-0.5"),
    ("lambda-1", lambda: BASE.replace(environment=dict(BASE.environment.model_dump(),
                                                        contact_ratio=1.0)),
     "contact_ratio", "1.0"),
    ("lambda-above-1", lambda: _env(contact_ratio=1.2), "contact_ratio", "1.2"),
    ("lambda-0", lambda: _env(contact_ratio=0.0), "contact_ratio", "0.0"),
    ("lambda-negative", lambda: _env(contact_ratio=-0.3), "contact_ratio", "-0.3"),
    ("lambda-preset", lambda: plant_preset("paper", contact_ratio=1.0), "contact_ratio", "1.0"),
    ("unknown-field-ctor",
     lambda: LinkParams(length=1.0, tip_mass=1.0, stiffness=1.0, stiffnes=2.0), "stiffnes", "2.0"),
    ("unknown-field-replace", lambda: _link(stiffnes=2.0), "stiffnes", None),
    ("string", lambda: _link(stiffness="143.8"), "stiffness", "'143.8'"),
    ("bool-for-float", lambda: _link(stiffness=True), "stiffness", "True"),
    ("string-for-bool", lambda: _link(kelvin_voigt="yes"), "kelvin_voigt", "'yes'"),
    ("int-for-bool", lambda: _link(kelvin_voigt=1), "kelvin_voigt", "1"),
    ("bad-law", lambda: BASE.friction.replace(law="coulomb"), "law", "'coulomb'"),
    ("nested-nan",
     lambda: BASE.replace(link=dict(BASE.link.model_dump(), stiffness=float("nan"))),
     "link.stiffness", "nan"),
    ("sample-time-nan", lambda: SimSettings(sample_time=float("nan")), "sample_time", "nan"),
    ("substeps-float", lambda: SimSettings(substeps=1.5), "substeps", "1.5"),
    ("duration-not-whole", lambda: SimSettings(duration=1.0005), "duration", "1.0005"),
    ("initial-nan", lambda: InitialState(tip_angle=float("nan")), "tip_angle", "nan"),
    ("pd-negative-kd", lambda: PDController(kp=1.0, kd=-1.0), "kd", "-1.0"),
]


@pytest.mark.parametrize("build,field,value", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_input_raises_parameter_error_naming_field_and_value(build, field, value):
    with pytest.raises(ParameterError) as info:
        build()
    msg = str(info.value)
    assert isinstance(info.value, ValueError)
    assert re.search(rf"\b{re.escape(field)}\b", msg), msg
    if value is not None:
        assert value in msg, msg


def test_range_is_stated():
    with pytest.raises(ParameterError, match=r"greater than 0"):
        _link(stiffness=-1.0)
    with pytest.raises(ParameterError, match=r"0 < λ < 1.*link_model = \"beam\""):
        BASE.replace(environment=dict(BASE.environment.model_dump(), contact_ratio=1.0))
    # the environment alone accepts tip contact: the beam plant takes λ = 1
    assert _env(contact_ratio=1.0).contact_ratio == 1.0


def test_objects_are_frozen_and_replace_revalidates():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="frozen"):
        BASE.link.stiffness = 1.0  # type: ignore[misc]
    assert BASE.link.replace(stiffness=100.0).stiffness == 100.0
    assert BASE.link.stiffness == pytest.approx(2.51 * G)  # original untouched
    env = BASE.environment.replace(contact_ratio=0.7)
    # nested models as objects or dicts
    assert BASE.replace(environment=env).environment.contact_ratio == 0.7
    assert BASE.replace(environment=env.model_dump()).environment == env
    with pytest.raises(ParameterError, match="contact_ratio"):
        BASE.replace(environment=dict(env.model_dump(), contact_ratio=1.5))


def test_direct_construction_roundtrip():
    pl = PlantParams(motor=MotorParams(**BASE.motor.model_dump()),
                     friction=FrictionParams(coulomb_torque=1.0),
                     link=LinkParams(**BASE.link.model_dump()),
                     environment=EnvironmentParams(**BASE.environment.model_dump()),
                     beam=BASE.beam)
    assert pl == BASE


# --------------------------------------------------------------------------- failure results
def _unsaturated():
    # the ±10 V amplifier limit bounds a saturated loop (k_p = 1e5 just chatters and completes),
    # so the instability needs an amplifier that never saturates
    return BASE.replace(motor=dict(BASE.motor.model_dump(), saturation_voltage=1e9))


def test_saturated_high_gain_loop_stays_bounded():
    res = simulate(BASE, PDController(kp=1e5, kd=0.0, trajectory=PaperTrajectory()),
                   SimSettings(duration=2.0))
    assert res.status == "completed"
    assert np.max(np.abs(res["applied_voltage"])) == 10.0


@pytest.mark.parametrize("method", ["compiled", "python"])
def test_unstable_gain_gives_diverged_result(method):
    settings = SimSettings(duration=2.0)
    res = simulate(_unsaturated(), PDController(kp=1e5, kd=0.0, trajectory=PaperTrajectory()),
                   settings, method=method)
    assert res.status == "diverged" and not res.success
    # measured: diverges at t = 0.953 s; the log keeps samples up to 0.952 s
    m = re.search(r"diverged at t = ([0-9.eE+-]+) s", res.message)
    assert m, res.message
    t_fail = float(m.group(1))
    assert 0.0 < t_fail < settings.duration
    t = res["time"]
    assert t[-1] == pytest.approx(t_fail - settings.sample_time, abs=1e-9)
    assert len(t) < settings.n_ticks + 1
    for name, values in res.signals.items():
        assert len(values) == len(t), name
        assert np.all(np.isfinite(values)), name
    assert np.all(np.abs(res["motor_angle"]) <= settings.divergence_angle)
    with pytest.raises(SimulationError, match="diverged") as info:
        res.raise_for_status()
    assert info.value.result is res
    with pytest.raises(SimulationError):
        simulate(_unsaturated(), PDController(kp=1e5, kd=0.0, trajectory=PaperTrajectory()),
                 settings, method=method, raise_on_failure=True)


def test_compiled_method_rejects_plain_python_controller():
    class Zero:
        def step(self, k, t, y):
            return 0.0

    with pytest.raises(ParameterError, match=r"method='python'"):
        simulate(BASE, Zero(), SimSettings(duration=0.01), method="compiled")
    # the same object is fine on the Python loop, and matches the compiled HoldVoltage(0)
    loop = simulate(BASE, Zero(), SimSettings(duration=0.5), method="python",
                    initial=InitialState(tip_angle=0.02))
    fast = simulate(BASE, HoldVoltage(voltage=0.0), SimSettings(duration=0.5),
                    initial=InitialState(tip_angle=0.02))
    for name in fast.signals:
        np.testing.assert_array_equal(loop[name], fast[name])


def test_simulate_rejects_bad_arguments():
    ctrl = HoldVoltage(voltage=0.0)
    with pytest.raises(ParameterError, match="bogus"):
        simulate(BASE, ctrl, SimSettings(duration=0.01), method="bogus")
    with pytest.raises(ParameterError, match="settings"):
        simulate(BASE, ctrl, {"duration": 0.01})
    with pytest.raises(ParameterError, match="plant"):
        simulate(BASE.model_dump(), ctrl, SimSettings(duration=0.01))
    with pytest.raises(ParameterError, match="step"):
        simulate(BASE, object(), SimSettings(duration=0.01), method="python")
