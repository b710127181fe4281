"""The Gymnasium environments: registration and the checker, spaces and their bounds, the
reward and the endings, seeding and randomisation, the vector env's autoreset modes and
wrappers, the SB3 adapter's conventions, render(), a policy as a controller, bad input."""

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.error import ResetNeeded  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode  # noqa: E402

from flexarm.envs import ENV_ID, OBS_NAMES, FlexarmEnv, FlexarmVectorEnv  # noqa: E402
from flexarm.envs.sb3 import SB3VecEnv  # noqa: E402
from flexarm.errors import ParameterError  # noqa: E402
from flexarm.plant.layout import Y_FE, Y_THT  # noqa: E402

# 3.5 s episodes: the paper's arm touches at ≈ 3 s (θe = 25° = θd(3 s)); t_p inside
SHORT = {"episode_length": 3.5, "overrides": {"metrics.t_p": 3.2}}
RANGES = {"contact_ratio": (0.6, 0.9), "surface_angle_deg": (20.0, 28.0),
          "tip_mass_rel": (-0.2, 0.2)}
I_THM, I_DTHM, I_THD = (OBS_NAMES.index(n) for n in ("motor_angle", "motor_rate", "theta_d"))


def _pd(obs):
    """A PD on the motor angle towards θd, as a normalised action (±1 = ±10 V)."""
    u = 200.0 * (obs[..., I_THD] - obs[..., I_THM]) - 20.0 * obs[..., I_DTHM]
    return np.clip(u / 10.0, -1.0, 1.0)[..., None].astype(np.float32)


# ------------------------------------------------------------------ registration, checker
def test_registered_env_passes_the_checker_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(ENV_ID, scenario="paper-08", control_period=0.01, **SHORT)
        check_env(env.unwrapped)  # render modes through the spec, close twice
        env.close()
    volts = gym.make(ENV_ID, action="voltage", control_period=0.01, **SHORT)
    with warnings.catch_warnings():  # the raw-voltage form is not normalised, by intent
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space")
        check_env(volts.unwrapped, skip_render_check=True)
    assert env.unwrapped.spec.id == ENV_ID
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert volts.action_space == gym.spaces.Box(-10.0, 10.0, (1,), np.float32)
    assert env.observation_space.dtype == np.float32


def test_the_module_prefix_registers_in_a_fresh_interpreter():
    code = ("import gymnasium as gym; e = gym.make('flexarm.envs:flexarm/FlexibleArm-v0', "
            "episode_length=1.0); print(type(e.unwrapped).__name__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "FlexarmEnv"


def test_flexarm_imports_without_gymnasium():
    code = ("import sys; sys.modules['gymnasium'] = None; import flexarm\n"
            "try:\n    import flexarm.envs\nexcept ImportError as e:\n    print(e)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert "pip install 'flexarm[rl]'" in out.stdout


def test_make_vec_uses_the_vector_entry_point_and_scenario_forms(tmp_path):
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                        episode_length=1.0, control_period=0.01)
    assert isinstance(venv.unwrapped, FlexarmVectorEnv) and venv.num_envs == 3
    from flexarm.io.scenario import load_scenario, scenario_to_toml

    s = load_scenario("paper-07")
    path = tmp_path / "mine.toml"
    path.write_text(scenario_to_toml(s))
    for form in (s, path, str(path)):
        env = FlexarmEnv(form, episode_length=1.0)
        assert env.plant == s.plant and env.arms.scenario.plant.environment.contact_ratio == 0.7


# ------------------------------------------------------------------ simulate, exactly
def test_apidsmc_through_the_env_is_simulate():
    from flexarm.jobs import scenario_of
    from flexarm.sim.engine import simulate

    env = FlexarmEnv("paper-08", action="voltage", **SHORT)
    s, settings = env.arms.scenario, env.settings
    stepper = s.controller.stepper(s.plant, settings)
    stepper.reset()
    env.reset(seed=0)
    usat = s.plant.motor.saturation_voltage
    for k in range(settings.n_ticks):
        u = stepper.step(k, k * settings.sample_time, env.measurement)
        _, _, term, trunc, info = env.step(np.array([min(max(u, -usat), usat)]))
        assert not term
    assert trunc
    r = simulate(s.plant, s.controller, settings, metric_windows=(3.0, 3.2))
    assert env.measurement[Y_FE] == r["contact_force"][-1]  # bit for bit
    m = info["episode_metrics"]
    km = _kernel_metrics(r)
    for key in ("e_p_deg", "e_f_N", "t_contact_s", "force_final_N", "time_saturated_s"):
        assert m[key] == km[key], key
    assert 2.5 < m["t_contact_s"] < 3.5
    assert scenario_of("paper-08").plant == s.plant


def _kernel_metrics(result):
    from flexarm.sim._online_metrics import metrics_from_accumulator

    return metrics_from_accumulator(result.kernel_metrics, result.kernel_metric_config,
                                    result.settings.sample_time)


def test_a_policy_as_a_controller_is_the_env_rollout():
    from flexarm.envs.policy import simulate_policy

    env = FlexarmEnv("paper-08", control_period=0.01, **SHORT)
    obs, _ = env.reset(seed=0)
    while True:
        obs, _, term, trunc, info = env.step(_pd(obs))
        if term or trunc:
            break
    r = simulate_policy(lambda o: _pd(o)[0], env)
    assert r.settings.sample_time == 0.01
    assert r["contact_force"][-1] == env.measurement[Y_FE]
    assert _kernel_metrics(r)["e_p_deg"] == info["episode_metrics"]["e_p_deg"]


# ------------------------------------------------------------------ spaces
def test_observation_bounds_are_the_physical_range():
    env = FlexarmEnv("paper-08", randomize={"contact_ratio": (0.6, 0.9)}, episode_length=1.0)
    m, link = env.plant.motor, env.plant.link
    stall = m.torque_constant * m.gear_ratio * m.saturation_voltage
    high = env.observation_space.high
    assert high[OBS_NAMES.index("contact_force")] == pytest.approx(2 * stall / (0.6 * link.length))
    assert high[OBS_NAMES.index("coupling_torque")] == pytest.approx(2 * stall)
    no_load = m.torque_constant * m.saturation_voltage / (m.viscous_friction * m.gear_ratio)
    assert high[OBS_NAMES.index("motor_rate")] == pytest.approx(10 * no_load, rel=1e-6)
    assert high[I_THM] == pytest.approx(math.pi)
    assert high[OBS_NAMES.index("time")] == 1.0


def test_pd_rollout_stays_in_the_space_and_the_reward_switches_to_force():
    env = FlexarmEnv("paper-08", control_period=0.01, **SHORT)
    obs, _ = env.reset(seed=0)
    T, rewards, contact = 0.01, [], None
    while True:
        obs, r, term, trunc, info = env.step(_pd(obs))
        assert env.observation_space.contains(obs)
        y = env.measurement
        contact = info["contact_time"]
        if contact is None:  # tracking, degrees, per second
            e = math.degrees(_theta_d(env) - y[Y_THT])
            assert r == pytest.approx(-T * 0.25 * e * e, rel=1e-5, abs=1e-12)
        else:  # force in units of F_d
            assert r == pytest.approx(-T * 100.0 * ((20.0 - y[Y_FE]) / 20.0) ** 2, rel=1e-12)
        rewards.append(r)
        if term or trunc:
            break
    assert trunc and not term and 2.5 < contact < 3.5
    assert info["termination"] == ("truncated",)


def _theta_d(env):
    from flexarm.control.trajectory import trajectory

    return trajectory(env.arms.traj, env.arms.K[0] * env.settings.sample_time)[0]


def test_reward_weights_and_episode_length_independence():
    def rollout(**kw):
        env = FlexarmEnv("paper-08", control_period=0.01, **kw)
        obs, _ = env.reset(seed=0)
        out = []
        for _ in range(320):  # past the contact at ≈ 3 s
            obs, r, *_ = env.step(_pd(obs))
            out.append(r)
        return np.array(out), env.arms.contact_time(0)

    base, tc = rollout(episode_length=3.5, overrides={"metrics.t_p": 3.2})
    longer, _ = rollout(episode_length=7.0)
    np.testing.assert_array_equal(base, longer)
    k = int(math.ceil(tc / 0.01))  # the first step in contact
    heavier, _ = rollout(episode_length=3.5, tracking_weight=0.75, force_weight=300.0,
                         overrides={"metrics.t_p": 3.2})
    np.testing.assert_allclose(heavier, 3.0 * base, rtol=1e-12)
    tracking_only, _ = rollout(episode_length=3.5, force_weight=0.0,
                               overrides={"metrics.t_p": 3.2})
    np.testing.assert_array_equal(tracking_only[:k - 1], base[:k - 1])
    assert np.all(tracking_only[k + 1:] == 0.0) and np.all(base[k + 1:] < 0.0)


# ------------------------------------------------------------------ endings
def test_workspace_termination_charges_the_time_left_and_then_step_raises():
    env = FlexarmEnv("paper-08", control_period=0.01, episode_length=2.0,
                     workspace_deg=(-90.0, 5.0), termination_cost=7.0)
    env.reset(seed=0)
    with pytest.raises(ResetNeeded):
        FlexarmEnv("paper-08", episode_length=1.0).step(np.array([0.0]))
    for _ in range(200):
        obs, r, term, trunc, info = env.step(np.array([1.0], dtype=np.float32))
        if term:
            break
    k = int(env.arms.K[0])
    assert term and not trunc and info["termination"] == ("workspace",)
    assert math.degrees(env.measurement[Y_THT]) > 5.0
    tracking = -0.01 * 0.25 * math.degrees(_theta_d(env) - env.measurement[Y_THT]) ** 2
    assert r == pytest.approx(tracking - 7.0 * (2.0 - k * 0.01), rel=1e-9)
    with pytest.raises(ResetNeeded, match="after the episode ended"):
        env.step(np.array([0.0]))


def test_contact_loss_terminates_after_the_stated_time():
    env = FlexarmEnv("paper-08", control_period=0.01, episode_length=5.0, max_contact_loss=0.2)
    obs, _ = env.reset(seed=0)
    while math.isnan(env.arms.contact_time(0)):
        obs, *_ = env.step(_pd(obs))
    t_lost = None
    for _ in range(200):
        obs, r, term, trunc, info = env.step(np.array([-1.0]))
        if obs[OBS_NAMES.index("contact")] == 0.0 and t_lost is None:
            t_lost = obs[OBS_NAMES.index("time")]
        if term:
            break
    assert info["termination"] == ("contact_lost",)
    assert 0.2 < obs[OBS_NAMES.index("time")] - t_lost <= 0.2 + 0.01 + 1e-6


def test_leaving_the_physical_range_terminates_as_diverged_and_is_clipped():
    env = FlexarmEnv("paper-08", control_period=0.01, episode_length=1.0)
    env.reset(seed=0)
    j = OBS_NAMES.index("motor_rate")
    env.arms.obs_high[j] = 0.01  # a tighter range than the push below reaches
    for _ in range(100):
        obs, r, term, trunc, info = env.step(np.array([1.0]))
        if term:
            break
    assert info["termination"] == ("diverged",) and obs[j] == np.float32(0.01)
    assert info["message"].startswith("diverged at t = ") and "in mode (free" in info["message"]
    off = FlexarmEnv("paper-08", control_period=0.01, episode_length=1.0,
                     terminate_on_divergence=False)
    off.reset(seed=0)
    off.arms.obs_high[j] = 0.01
    for _ in range(100):
        obs, r, term, trunc, info = off.step(np.array([1.0]))
    assert trunc and not term and obs[j] == np.float32(0.01)


# ------------------------------------------------------------------ seeding, randomisation
def test_seeding_is_exact_and_ranges_persist_across_100_autoresets():
    def draws(seed):
        venv = FlexarmVectorEnv(1, "paper-08", randomize=RANGES, control_period=0.01,
                                episode_length=0.02)
        venv.reset(seed=seed)
        lams = [venv.arms.plants[0].environment.contact_ratio]
        act = np.zeros((1, 1), dtype=np.float32)
        while len(lams) < 101:
            _, _, term, trunc, _ = venv.step(act)
            if term[0] or trunc[0]:
                venv.step(act)  # next-step autoreset: draws the next arm
                lams.append(venv.arms.plants[0].environment.contact_ratio)
        thetas = venv.arms.plants[0].environment.surface_angle
        return np.array(lams), thetas

    a, th = draws(5)
    b, _ = draws(5)
    c, _ = draws(6)
    np.testing.assert_array_equal(a, b)
    assert len(set(a)) == 101 and np.all((0.6 <= a) & (a <= 0.9))
    assert not np.array_equal(a, c)
    assert math.radians(20.0) <= th <= math.radians(28.0)
    env = FlexarmEnv("paper-08", randomize=RANGES, episode_length=1.0)
    env.reset(seed=1, options={"contact_ratio": (0.5, 0.5)})  # one episode's override
    assert env.plant.environment.contact_ratio == 0.5
    env.reset()
    assert 0.6 <= env.plant.environment.contact_ratio <= 0.9


# ------------------------------------------------------------------ vector env
def test_vector_env_equals_single_envs_stepped_alike():
    n = 3
    venv = FlexarmVectorEnv(n, "paper-08", randomize=RANGES, control_period=0.01, **SHORT)
    obs_v, _ = venv.reset(seed=11)
    singles = []
    for i in range(n):  # the same arms as the vector env drew, one env each
        plant = venv.arms.plants[i]
        env = FlexarmEnv("paper-08", control_period=0.01, **SHORT)
        env.reset(seed=0)
        a = env.arms
        a.plants[0] = plant
        for name in ("P", "X", "MODE", "Y", "NSUB", "MC"):
            getattr(a, name)[0] = getattr(venv.arms, name)[i]
        singles.append(env)
    obs_s = obs_v.copy()
    for _ in range(340):
        obs_v, r_v, *_ = venv.step(_pd(obs_v))
        for i, env in enumerate(singles):
            o, r, *_ = env.step(_pd(obs_s[i]))
            obs_s[i] = o
            assert r == r_v[i]
        np.testing.assert_array_equal(obs_v, obs_s)
    assert venv.observation_space.shape == (n, len(OBS_NAMES))


def _ending_venv(mode, n=3):
    """Arm 1 ends (workspace) within a few steps, the others do not."""
    venv = FlexarmVectorEnv(n, "paper-08", control_period=0.01, episode_length=1.0,
                            workspace_deg=(-90.0, 1.0), autoreset_mode=mode)
    venv.reset(seed=0)
    act = np.zeros((n, 1), dtype=np.float32)
    act[1] = 1.0
    for _ in range(100):
        out = venv.step(act)
        if out[2][1]:
            return venv, act, out
    raise AssertionError("arm 1 never left the workspace")


def test_next_step_autoreset():
    venv, act, (obs, rew, term, trunc, info) = _ending_venv(AutoresetMode.NEXT_STEP)
    assert term.tolist() == [False, True, False]
    assert info["termination"][1] == ("workspace",) and info["_termination"].tolist() == [
        False, True, False]
    obs2, rew2, term2, trunc2, _ = venv.step(act)
    assert rew2[1] == 0.0 and not term2[1] and obs2[1, OBS_NAMES.index("time")] == 0.0
    assert obs2[0, OBS_NAMES.index("time")] > obs[0, OBS_NAMES.index("time")]


def test_same_step_autoreset_and_the_sb3_adapter():
    venv, act, (obs, rew, term, trunc, info) = _ending_venv(AutoresetMode.SAME_STEP)
    assert obs[1, OBS_NAMES.index("time")] == 0.0  # already reset
    assert info["final_obs"][1][OBS_NAMES.index("time")] > 0.0
    assert info["final_info"]["termination"][1] == ("workspace",)
    sb3 = SB3VecEnv(2, "paper-08", control_period=0.01, episode_length=0.03)
    sb3.seed(3)
    first = sb3.reset()
    for _ in range(3):
        sb3.step_async(np.zeros((2, 1)))
        obs, rewards, dones, infos = sb3.step_wait()
    assert dones.tolist() == [True, True] and rewards.dtype == np.float32
    assert infos[0]["TimeLimit.truncated"] and infos[0]["terminal_observation"][
        OBS_NAMES.index("time")] == pytest.approx(0.03)
    np.testing.assert_array_equal(obs, first)  # reset to the same (unrandomised) arms
    assert "e_p_deg" in infos[1]["episode_metrics"]


def test_disabled_autoreset_refuses_ended_arms_until_reset_mask():
    venv, act, (obs, *_rest) = _ending_venv(AutoresetMode.DISABLED)
    with pytest.raises(ResetNeeded, match=r"arms \[1\]"):
        venv.step(act)
    before = venv.arms.K.copy()
    obs, _ = venv.reset(options={"reset_mask": np.array([False, True, False])})
    assert venv.arms.K.tolist() == [before[0], 0, before[2]]
    venv.step(act * 0)
    with pytest.raises(ParameterError, match="reset_mask"):
        venv.reset(options={"reset_mask": [True, False, True]})


def test_gymnasium_vector_wrappers():
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                        control_period=0.01, episode_length=0.05)
    venv = gym.wrappers.vector.RecordEpisodeStatistics(venv)
    venv = gym.wrappers.vector.NormalizeObservation(venv)
    venv = gym.wrappers.vector.ClipAction(venv)
    venv.reset(seed=0)
    info = {}
    for _ in range(5):
        _, _, _, trunc, info = venv.step(np.full((2, 1), 3.0, dtype=np.float32))
    assert trunc.all() and info["episode"]["l"].tolist() == [5, 5]
    assert np.all(info["episode"]["r"] < 0)


# ------------------------------------------------------------------ render
def test_render_rgb_array_draws_the_arm_and_the_force():
    env = gym.make(ENV_ID, render_mode="rgb_array", control_period=0.01, **SHORT)
    obs, _ = env.reset(seed=0)
    free = env.render()
    assert free.shape == (400, 400, 3) and free.dtype == np.uint8
    while not obs[OBS_NAMES.index("contact")]:
        obs, *_ = env.step(_pd(obs))
    for _ in range(30):
        obs, *_ = env.step(_pd(obs))
    touching = env.render()
    red = (touching[..., 0] > 180) & (touching[..., 1] < 120) & (touching[..., 2] < 120)
    assert red.sum() > 20 and not np.array_equal(free, touching)
    env.close()


# ------------------------------------------------------------------ bad input
def test_actions_clipped_by_rule_or_refused_with_the_range():
    env = FlexarmEnv("paper-08", episode_length=1.0)
    env.reset(seed=0)
    ref = FlexarmEnv("paper-08", episode_length=1.0)
    ref.reset(seed=0)
    o1 = env.step(np.array([np.nextafter(np.float32(1), np.float32(2))], dtype=np.float32))[0]
    o2 = ref.step(np.array([1.0]))[0]
    np.testing.assert_array_equal(o1, o2)  # float32 rounding past 1: clipped to 1
    for bad, msg in ((np.array([1.5]), r"action\[0\] = 1.5: .*\[-1, 1\]"),
                     (np.array([np.nan]), r"action\[0\] = nan"),
                     (np.array([0.1, 0.2]), r"shape \(2,\).*shape \(1,\)"),
                     (0.5, r"shape \(\)")):
        with pytest.raises(ParameterError, match=msg):
            env.step(bad)
    volts = FlexarmEnv("paper-08", action="voltage", episode_length=1.0)
    volts.reset(seed=0)
    with pytest.raises(ParameterError, match=r"\[-10, 10\] V"):
        volts.step(np.array([10.5]))
    venv = FlexarmVectorEnv(2, "paper-08", episode_length=1.0)
    venv.reset(seed=0)
    with pytest.raises(ParameterError, match=r"shape \(2,\).*shape \(2, 1\)"):
        venv.step(np.zeros(2))


@pytest.mark.parametrize("ranges, msg", [
    ({"contact_ratio": 0.8}, r"\['contact_ratio'\] = 0.8: need a \(low, high\) pair.*0 < low"),
    ({"surface_angle_deg": (80.0, 90.0)}, r"surface_angle_deg.*valid range 0 < low ≤ high ≤ 30°"),
    ({"surface_angle_deg": (-5.0, 20.0)}, r"surface_angle_deg.*valid range 0 < low"),
    ({"contact_ratio": (0.9, 0.6)}, r"contact_ratio.*0 < low ≤ high < 1"),
    ({"tip_mass_rel": (-1.5, 0.0)}, r"tip_mass_rel.*-1 < low"),
    ({"colour": (0, 1)}, r"keys \['colour'\]: valid keys are"),
])
def test_bad_ranges_are_refused_naming_key_value_and_range(ranges, msg):
    with pytest.raises(ParameterError, match=msg):
        FlexarmEnv("paper-08", randomize=ranges)
    env = FlexarmEnv("paper-08", episode_length=1.0)
    with pytest.raises(ParameterError, match="reset option"):
        env.reset(seed=0, options=ranges)


def test_bad_task_and_scenario_are_refused():
    with pytest.raises(ParameterError, match=r"control_period = 0\.003"):
        FlexarmEnv("paper-08", control_period=0.003)  # 10 s is not a whole number of them
    with pytest.raises(ParameterError, match="force_weight"):
        FlexarmEnv("paper-08", force_weight=-1.0)
    with pytest.raises(ParameterError, match="workspace_deg"):
        FlexarmEnv("paper-08", workspace_deg=(10.0, -10.0))
    with pytest.raises(ParameterError, match="num_envs = 0"):
        FlexarmVectorEnv(0)
    with pytest.raises(ParameterError, match="render_mode"):
        FlexarmEnv("paper-08", render_mode="ascii")
