"""Fuzzed scenario tables and ``--set`` values: a scenario or one ParameterError, never
another exception (no traceback reaches a user)."""

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexarm.errors import ParameterError
from flexarm.io.scenario import Scenario, apply_overrides, load_scenario, scenario_from_dict

SECTIONS = {
    "plant": {"motor": ["inertia", "viscous_friction", "gear_ratio", "torque_constant",
                        "saturation_voltage"],
              "link": ["length", "tip_mass", "stiffness", "damping_ratio", "kelvin_voigt"],
              "environment": ["stiffness", "damping", "surface_angle", "surface_angle_deg",
                              "contact_ratio", "contact_law"],
              "friction": ["coulomb_torque", "law"]},
    "controller": {"": ["kind", "observer", "desired_force", "k_s", "eta1", "feedforward",
                        "learning_rate", "trajectory", "no_such_field"]},
    "sim": {"": ["sample_time", "duration", "substeps", "divergence_angle"]},
    "metrics": {"": ["t_c", "t_p"]},
    "nominal": {"motor": ["viscous_friction"], "environment": ["contact_ratio"]},
}
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64), st.integers(-10**12, 10**12),
    st.booleans(), st.text(max_size=12),
    st.sampled_from(["apidsmc", "pd", "explicit-force", "karnopp", "eq19", "bilateral",
                     "abs", "none"]),
    st.lists(st.floats(-10, 10), max_size=3), st.dictionaries(st.text(max_size=5),
                                                              st.integers(), max_size=2))


@st.composite
def tables(draw):
    data = {"name": draw(st.sampled_from(["fuzz", "", 3]))}
    for section in draw(st.lists(st.sampled_from(sorted(SECTIONS)), max_size=4, unique=True)):
        table = {}
        for sub, keys in SECTIONS[section].items():
            chosen = draw(st.lists(st.sampled_from(keys), max_size=3, unique=True))
            target = table if not sub else table.setdefault(sub, {})
            for key in chosen:
                target[key] = draw(VALUES)
        data[section] = table if draw(st.booleans()) else draw(VALUES)
    if draw(st.booleans()):
        data["preset"] = draw(st.sampled_from(["paper", "table1_si", "nope"]))
    return data


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tables())
def test_a_fuzzed_table_is_a_scenario_or_one_clear_error(data):
    try:
        s = scenario_from_dict(data)
    except ParameterError as exc:
        assert str(exc) and "\n" not in str(exc).strip()
    else:
        assert isinstance(s, Scenario)


KEYS = st.sampled_from(["plant.environment.contact_ratio", "controller.observer",
                        "controller.kind", "sim.duration", "metrics.t_p", "preset",
                        "plant.link.tip_mass", "nominal.motor.viscous_friction",
                        "design.environment.surface_angle_deg", "controller.nope", "nope",
                        "plant", "sim.duration.x"])
RAW = st.one_of(st.text(max_size=10), st.sampled_from(["0.7", "true", "1e400", "nan", "-1",
                                                        '"abs"', "{kind = 'ramp'}", "[1,2]",
                                                        "pd", "table1_si", "=", ""]))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(KEYS, RAW), min_size=1, max_size=3))
def test_fuzzed_set_values_are_applied_or_refused_in_one_line(pairs):
    base = load_scenario("paper-08")
    try:
        s = apply_overrides(base, [f"{k}={v}" for k, v in pairs])
    except ParameterError as exc:
        assert str(exc)
    else:
        assert isinstance(s, Scenario)
