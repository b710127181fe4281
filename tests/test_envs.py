"""The Gymnasium environments: the checker, seeding, bad actions, and N arms = N envs."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from flexarm.envs.arm import OBS_NAMES, FlexarmEnv, FlexarmVectorEnv  # noqa: E402
from flexarm.errors import ParameterError  # noqa: E402
from flexarm.params import SimSettings  # noqa: E402

SETTINGS = SimSettings(duration=3.5)
OPTIONS = {"contact_ratio": (0.6, 0.9), "surface_angle_deg": (20.0, 30.0),
           "tip_mass_rel": (-0.2, 0.2)}


def _pd(obs):
    i, j = OBS_NAMES.index("motor_angle"), OBS_NAMES.index("theta_d")
    return np.clip(200.0 * (obs[..., j] - obs[..., i]) - 20.0 * obs[..., 1], -10.0, 10.0)


# the action is the voltage in volts (±10 V, as the issue asks), not a normalised [−1, 1]
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space:UserWarning")
def test_single_env_passes_the_checker_and_is_seeded():
    env = FlexarmEnv(SETTINGS)
    check_env(env, skip_render_check=True)
    a, _ = env.reset(seed=3, options=OPTIONS)
    lam_a = env.unwrapped._arms.plants[0].environment.contact_ratio
    b, _ = env.reset(seed=3, options=OPTIONS)
    assert env.unwrapped._arms.plants[0].environment.contact_ratio == lam_a
    np.testing.assert_array_equal(a, b)


def test_pd_rollout_touches_the_surface_and_the_reward_switches_to_force():
    env = FlexarmEnv(SETTINGS)
    obs, _ = env.reset(seed=0)
    total, contact = 0.0, None
    for _ in range(SETTINGS.n_ticks):
        obs, r, term, trunc, info = env.step(np.array([_pd(obs)]))
        assert r <= 0.0
        total += r
        if info["contact_time"] is not None and contact is None:
            contact = info["contact_time"]
        if term or trunc:
            break
    assert trunc and not term
    assert contact is not None and 2.5 < contact < 3.5
    assert np.isfinite(total)


@pytest.mark.parametrize("bad", [np.array([11.0]), np.array([np.nan])])
def test_bad_actions_are_refused(bad):
    env = FlexarmEnv(SETTINGS)
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="action"):
        env.step(bad)


def test_vector_env_equals_single_envs_stepped_alike():
    n = 4
    venv = FlexarmVectorEnv(n, SETTINGS)
    obs_v, _ = venv.reset(seed=11, options=OPTIONS)
    singles = []
    for i in range(n):  # the same arms as the vector env drew, one env each
        env = FlexarmEnv(SETTINGS)
        env.reset(seed=0)
        arms = env.unwrapped._arms
        arms.plants = [venv._arms.plants[i]]
        arms.P, arms.X = venv._arms.P[i:i + 1].copy(), venv._arms.X[i:i + 1].copy()
        arms.MODE, arms.NSUB = venv._arms.MODE[i:i + 1].copy(), venv._arms.NSUB[i:i + 1].copy()
        singles.append(env)
    obs_s = obs_v.copy()
    for _ in range(400):
        act = _pd(obs_v)
        obs_v, r_v, *_ = venv.step(act)
        for i, env in enumerate(singles):
            o, r, *_ = env.step(np.array([_pd(obs_s[i])]))
            obs_s[i] = o
            assert r == pytest.approx(r_v[i], rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(obs_v, obs_s, rtol=1e-12, atol=1e-15)
    assert venv.observation_space.shape == (n, len(OBS_NAMES))
