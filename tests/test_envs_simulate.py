"""The environments on the engine's one sample loop: an environment of a scenario, driven by
the voltages of that scenario's own controller, reproduces ``simulate(scenario)`` bit for
bit — the lumped and the beam plant, with the sensors on (encoder quantisation, the rate by
differencing, an offset and seeded noise on Γ_l; the computation delay in the closed loop).

What each test would catch: a private copy of the physics or of the sensor model (every
signal compared exactly), a skipped sensor model (the measured signals, the controller's
voltages), a one-sample shift (every sample compared, the first ones included), the
vector env drifting from the single one (its arms compared with simulate too).
"""

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from flexarm.envs import FlexarmEnv, FlexarmVectorEnv
from flexarm.io.scenario import apply_overrides, load_scenario
from flexarm.plant.layout import MEASUREMENTS, NY, Y_DTHM, Y_GL, Y_THM
from flexarm.sim.engine import simulate

#: the sensors of the runs: every corruption flexarm models, a Γ_l noise of its own seed
SENSORS = {"sensors.encoder_resolution": 5e-4, "sensors.velocity": "difference",
           "sensors.torque_noise_std": 2e-3, "sensors.torque_offset": 1e-3, "sensors.seed": 7}
#: the measured signals, in the layout's order (the log's rows of the same names)
NAMES = tuple(name for name, _ in MEASUREMENTS)
# 3.5 s: the paper's arm touches the surface at ≈ 3 s (contact events inside the run)
RUN = {"sim.duration": 3.5, "metrics.t_p": 3.2}


def _scenario(link_model: str, **extra):
    settings = {"plant.link_model": link_model, **RUN, **SENSORS, **extra}
    return apply_overrides(load_scenario("paper-08"),
                           [f"{key}={value}" for key, value in settings.items()])


def _run(s):
    r = simulate(s.plant, s.controller, s.sim, initial=s.initial, sensors=s.sensors,
                 metric_windows=(s.metrics.t_c, s.metrics.t_p))
    assert r.status == "completed", r.message
    return r


def _log(r) -> np.ndarray:
    """simulate's true signals, shape (samples, NY), in the layout's order."""
    return np.stack([np.asarray(r[name]) for name in NAMES], axis=1)


def _sensed(true: np.ndarray, s) -> np.ndarray:
    """The documented sensor model applied to a true trace (numpy, written here: the
    quantum's rounding, the backward difference, the offset and the seeded noise)."""
    sens, T = s.sensors, s.sim.sample_time
    out = true.copy()
    res = sens.encoder_resolution
    out[:, Y_THM] = res * np.floor(true[:, Y_THM] / res + 0.5)
    out[0, Y_DTHM] = 0.0
    out[1:, Y_DTHM] = (out[1:, Y_THM] - out[:-1, Y_THM]) / T
    noise = np.random.default_rng(np.random.SeedSequence(sens.seed)).normal(
        0.0, sens.torque_noise_std, s.sim.n_ticks + 1)
    out[:, Y_GL] = true[:, Y_GL] + sens.torque_offset + noise[: len(true)]
    return out


def _drive(env, voltages):
    """Step ``env`` (action = volts) with ``voltages``, one per sample; the true and the
    measured signals of every sample, 0 included."""
    true, measured = [env.true_signals], [env.measurement]
    for u in voltages:
        _, _, term, trunc, info = env.step(np.array([u]))
        true.append(env.true_signals)
        measured.append(env.measurement)
        assert not term, info
    assert trunc
    return np.array(true), np.array(measured)


@pytest.fixture(scope="module", params=["lumped", "beam"])
def replayed(request):
    s = _scenario(request.param)
    r = _run(s)
    return s, r


def _held(r, s):
    """simulate's command voltages as the env's actions: within ±u_sat (what the plant got:
    the env refuses an action past its space, the kernel saturated these alike)."""
    usat = s.plant.motor.saturation_voltage
    return np.clip(np.asarray(r["command_voltage"])[:-1], -usat, usat)


def test_env_replaying_simulates_voltages_is_simulate(replayed):
    s, r = replayed
    env = FlexarmEnv(s, action="voltage")
    assert env.plant == s.plant and env.arms.nx == r.final_state.size
    obs, _ = env.reset(seed=0)
    true, measured = _drive(env, _held(r, s))
    np.testing.assert_array_equal(true, _log(r))  # every signal, every sample, bit for bit
    np.testing.assert_array_equal(env.arms.X[0], r.final_state)
    np.testing.assert_array_equal(measured, _sensed(_log(r), s))
    assert not np.array_equal(measured[:, Y_GL], true[:, Y_GL])  # the sensors are on
    assert not np.array_equal(measured[:, Y_DTHM], true[:, Y_DTHM])
    assert np.asarray(r["contact"]).any()  # the run has its contact events
    assert obs[Y_GL] == np.float32(measured[0, Y_GL])  # the observation is the measurement


def test_env_in_the_scenarios_own_closed_loop_is_simulate(replayed):
    """The scenario's controller fed the env's measurements (computation delay on): its
    voltages are those it gave inside simulate's compiled kernel, so the env measured what
    that kernel measured, sample for sample."""
    s0, _ = replayed
    s = apply_overrides(s0, ["sensors.computation_delay=true"])
    r = _run(s)
    env = FlexarmEnv(s, action="voltage")
    env.reset(seed=0)
    stepper = s.controller.stepper(s.plant, s.sim)
    stepper.reset()
    usat = s.plant.motor.saturation_voltage
    T = s.sim.sample_time
    true, applied = [env.true_signals], []
    for k in range(s.sim.n_ticks):
        u = stepper.step(k, k * T, env.measurement)
        env.step(np.array([min(max(u, -usat), usat)]))
        true.append(env.true_signals)
        applied.append(env.arms.UA[0])
    np.testing.assert_array_equal(np.array(true), _log(r))
    np.testing.assert_array_equal(np.array(applied), np.asarray(r["applied_voltage"])[:-1])
    assert np.asarray(r["applied_voltage"])[0] == 0.0  # the delay: nothing in sample 0


def test_vector_env_arms_are_simulate(replayed):
    s, r = replayed
    venv = FlexarmVectorEnv(2, s, action="voltage")
    venv.reset(seed=0)
    held = _held(r, s)
    log, true0 = _log(r), [venv.arms.Y[0].copy()]
    for u in held:
        venv.step(np.array([[u], [0.0]]))  # arm 1 driven otherwise: arms are independent
        true0.append(venv.arms.Y[0].copy())
    np.testing.assert_array_equal(np.array(true0), log)
    np.testing.assert_array_equal(venv.arms.YM[0], _sensed(log, s)[-1])
    assert not np.array_equal(venv.arms.Y[1], venv.arms.Y[0])
    assert venv.arms.YM.shape == (2, NY)


def test_scenario_forms_and_make_take_the_beam_and_the_sensors(tmp_path):
    import gymnasium as gym

    from flexarm.envs import ENV_ID
    from flexarm.io.scenario import scenario_to_toml

    s = _scenario("beam")
    path = tmp_path / "beam.toml"
    path.write_text(scenario_to_toml(s))
    for form in (s, path, str(path)):
        env = gym.make(ENV_ID, scenario=form, episode_length=0.05).unwrapped
        assert env.plant == s.plant and env.arms.scenario.sensors == s.sensors
        assert env.arms.nx == _state_size(s) > 6  # the beam's modes


def _state_size(s) -> int:
    from flexarm.plant.model import plant_vector, state_size

    return state_size(plant_vector(s.plant))


# ------------------------------------------------------------------ the scenario's own ranges
def test_scenario_key_paths_draw_as_flexarm_mc_parses_them():
    from flexarm.studies.montecarlo import parse_distribution

    s = load_scenario("paper-08")
    spec = {"plant.link.tip_mass": "rel(10%)", "initial.motor_angle_deg": "uniform(-2, -1)"}
    env = FlexarmEnv(s, episode_length=0.05, randomize=spec)
    env.reset(seed=3)
    rng = np.random.default_rng(3)  # gymnasium's seeding: the same generator
    mass = parse_distribution("plant.link.tip_mass=rel(10%)").draw(rng, s.plant.link.tip_mass)
    angle = parse_distribution("initial.motor_angle_deg=uniform(-2, -1)").draw(rng, 0.0)
    assert env.plant.link.tip_mass == mass != s.plant.link.tip_mass
    assert env.arms.X[0, 0] == pytest.approx(np.radians(angle), rel=1e-12)
    assert env.plant.link.stiffness == s.plant.link.stiffness
    # one episode's option, key by key, beside the named ranges
    env.reset(options={"plant.link.tip_mass": "uniform(0.5, 0.5000001)",
                       "contact_ratio": (0.75, 0.75)})
    assert 0.5 <= env.plant.link.tip_mass < 0.5000001
    assert env.plant.environment.contact_ratio == 0.75
    env.reset()
    assert abs(env.plant.link.tip_mass / s.plant.link.tip_mass - 1.0) <= 0.1


@pytest.mark.parametrize("spec, msg", [
    ({"plant.link.tip_mass": (0.1, 0.2)}, r"\['plant.link.tip_mass'\] = \(0.1, 0.2\): .*--dist"),
    ({"plant.link.tip_mas": "rel(5%)"}, r"unknown key 'tip_mas'"),
    ({"plant.link.tip_mass": "relx(5%)"}, r"expected key.path=uniform"),
    ({"plant.link.tip_mass": "uniform(-2, -1)"}, r"randomisation draw.*tip_mass"),
    ({"sim.duration": "rel(5%)"}, r"keys \['sim.duration'\]: valid keys"),
])
def test_bad_distributions_are_refused_naming_key_and_value(spec, msg):
    from flexarm.errors import ParameterError

    with pytest.raises(ParameterError, match=msg):
        FlexarmEnv("paper-08", episode_length=0.05, randomize=spec).reset(seed=0)


def test_sensor_noise_per_episode_or_the_scenarios():
    s = _scenario("lumped")
    same = FlexarmEnv(s, episode_length=0.01)
    fresh = FlexarmEnv(s, episode_length=0.01, sensor_noise="episode")
    g = []
    for env in (same, fresh):
        env.reset(seed=1)
        first = env.arms.NOISE[0].copy()
        env.reset()
        g.append((first, env.arms.NOISE[0].copy()))
    np.testing.assert_array_equal(g[0][0], g[0][1])  # the scenario's seed, each episode
    assert not np.array_equal(g[1][0], g[1][1]) and not np.array_equal(g[1][0], g[0][0])
    assert np.std(g[1][1]) == pytest.approx(s.sensors.torque_noise_std, rel=0.5)
