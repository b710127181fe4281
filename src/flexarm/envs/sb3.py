"""The vector environment as a Stable-Baselines3 ``VecEnv`` (SB3 is not a dependency).

``PPO("MlpPolicy", SB3VecEnv(16, scenario="paper-08", control_period=0.01))`` trains on
all arms stepped in one compiled call. SB3's conventions over Gymnasium's same-step
autoreset: ``step_wait`` returns (obs, rewards, dones, infos) with ``dones = terminated or
truncated``, the reset observation of an ended arm in ``obs`` and its last one in
``infos[i]["terminal_observation"]``, ``infos[i]["TimeLimit.truncated"]`` on truncation,
and the episode's ``termination`` and ``episode_metrics``
(:meth:`flexarm.envs.arms.Arms.episode_info`). ``seed()`` and ``set_options()`` apply at
the next ``reset()``, as SB3 expects.

The class derives from ``stable_baselines3.common.vec_env.VecEnv`` when SB3 is
installed (SB3 accepts only such an env) and from ``object`` otherwise, with the same
methods: what SB3 does not provide is tested without it.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode

from .arm import FlexarmVectorEnv

try:
    from stable_baselines3.common.vec_env import VecEnv as _VecEnvBase
except ImportError:  # SB3 is optional: the same class over object
    _VecEnvBase = object

#: whether the adapter is an SB3 VecEnv here (stable-baselines3 importable)
HAVE_SB3 = _VecEnvBase is not object


class SB3VecEnv(_VecEnvBase):
    """:class:`~flexarm.envs.arm.FlexarmVectorEnv` (same arguments, same-step autoreset)
    with SB3's ``VecEnv`` interface."""

    def __init__(self, num_envs: int = 1, scenario="paper-08", **kwargs):
        if "autoreset_mode" in kwargs:
            kwargs.pop("autoreset_mode")  # SB3's convention is the same-step autoreset
        self.venv = FlexarmVectorEnv(num_envs, scenario, autoreset_mode=AutoresetMode.SAME_STEP,
                                     **kwargs)
        obs_space = self.venv.single_observation_space
        act_space = self.venv.single_action_space
        if HAVE_SB3:
            super().__init__(self.venv.num_envs, obs_space, act_space)
        else:
            self.num_envs = self.venv.num_envs
            self.observation_space, self.action_space = obs_space, act_space
            self.reset_infos = [{} for _ in range(self.num_envs)]
        self._seed_next = None
        self._options_next: dict = {}
        self._actions = None
        self.render_mode = None

    # -- what SB3's base keeps for the next reset
    def seed(self, seed: int | None = None):
        """The seed of the next ``reset()`` (one generator draws every arm)."""
        self._seed_next = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def set_options(self, options=None) -> None:
        """Reset options (randomisation ranges) of the next ``reset()``."""
        self._options_next = dict(options or {})

    def reset(self):
        obs, _ = self.venv.reset(seed=self._seed_next, options=self._options_next or None)
        self._seed_next = None
        self._options_next = {}
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 1)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = [{} for _ in range(self.num_envs)]
        if dones.any():
            final_obs, final_info = info["final_obs"], info["final_info"]
            metrics = final_info["episode_metrics"]
            for i in np.flatnonzero(dones):
                infos[i] = {"terminal_observation": final_obs[i],
                            "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                            "termination": final_info["termination"][i],
                            "episode_metrics": {k: v[i].item() for k, v in metrics.items()
                                                if not k.startswith("_")}}
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    # -- the per-env attribute protocol: every arm is the same env
    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, (int, np.integer)) else indices

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs)
                for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]
