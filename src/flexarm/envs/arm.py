"""The flexible arm touching the surface as Gymnasium environments, one and N at a time.

One step is one control period T (the scenario's sample time unless ``control_period``
says): the action, a voltage, is held over it (zero-order hold, the engine's convention)
while the plant advances through the engine's own per-sample code
(:mod:`flexarm.sim._sample`, the code :func:`flexarm.simulate`'s compiled loop runs around
its controller): the scenario's link model (lumped, beam or any registered), its located
events, the computation delay and saturation, the metrics, and the scenario's sensor model.
The observation is float32: the measurement vector as the sensors give it
(``flexarm.plant.layout.MEASUREMENTS``: encoder quantisation, differenced rate, Γ_l offset
and seeded noise as ``[sensors]`` says; the true signals with ideal sensors), the time and
θd(t) (:data:`flexarm.envs.task.OBS_NAMES`), bounded by the plant's physical range. An
environment driven by a controller's voltages reproduces :func:`flexarm.simulate`'s run
of the scenario bit for bit (tests/test_envs_simulate.py). The task —
action form, reward, endings, range — is :mod:`flexarm.envs.task`'s; the randomisation
:mod:`flexarm.envs.randomization`'s.

Both environments are built from any scenario (a shipped name, a ``.toml`` path or a
:class:`~flexarm.io.scenario.Scenario`), registered as ``flexarm/FlexibleArm-v0``
(:mod:`flexarm.envs`).
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode

from ..errors import ParameterError
from ..sim._online_metrics import A_TCONTACT
from . import _step
from .arms import Arms, resolve
from .render import ArmDrawing
from .task import OBS_NAMES, Task

__all__ = ["OBS_NAMES", "FlexarmEnv", "FlexarmVectorEnv"]

_END = _step.END_TRUNCATED


def _spaces(arms: Arms):
    obs = spaces.Box(arms.obs_low.astype(np.float32), arms.obs_high.astype(np.float32),
                     dtype=np.float32)
    b = arms.action_bound
    act = spaces.Box(np.float32(-b), np.float32(b), shape=(1,), dtype=np.float32)
    return obs, act


def _action(action, shape):
    a = np.asarray(action, dtype=np.float64)
    if a.shape != shape:
        raise ParameterError(f"action of shape {a.shape} (value {np.asarray(action)!r}): the "
                             f"action space takes shape {shape}, one voltage per arm")
    return a.reshape(-1)


class FlexarmEnv(gym.Env):
    """One arm of ``scenario`` (default ``paper-08``) as a Gymnasium environment.

    Parameters
    ----------
    scenario : str, Path or Scenario
        The plant, its initial state, F_d, θd and the metric windows.
    overrides : mapping or list of "key=value", optional
        Changes to the scenario, as ``flexarm run --set``.
    randomize : dict, optional
        ``{key: (low, high)}`` ranges drawn anew every episode
        (:data:`flexarm.envs.randomization.PARAMETERS`); ``reset(options=...)`` overrides
        them key by key for one episode.
    render_mode : {"rgb_array", "human"}, optional
    **task
        The fields of :class:`flexarm.envs.task.Task`: ``control_period``,
        ``episode_length``, ``action`` ("normalized": a ∈ [−1, 1] is a·u_sat volts, or
        "voltage"), the reward weights and the endings.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array", "human"], "render_fps": 50}

    def __init__(self, scenario="paper-08", *, overrides=None, randomize=None,
                 render_mode: str | None = None, **task):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(f"render_mode = {render_mode!r}: valid modes are "
                                 f"{self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self.arms = Arms(1, resolve(scenario, overrides), Task(**task), randomize)
        self.observation_space, self.action_space = _spaces(self.arms)
        self._ended: bool | None = None  # None: never reset
        self._drawing = None

    @property
    def settings(self):
        """The :class:`~flexarm.params.SimSettings` an episode runs (period, length)."""
        return self.arms.settings

    @property
    def plant(self):
        """The arm of the current episode (:class:`~flexarm.params.PlantParams`)."""
        return self.arms.plants[0]

    @property
    def measurement(self) -> np.ndarray:
        """The measured signals at the current sample in float64 (layout ``Y_*``): what the
        scenario's sensors give (``[sensors]``: encoder, differenced rate, Γ_l offset and
        noise; the true signals with ideal sensors) — what a controller of
        :func:`flexarm.simulate` sees, and the observation's first entries before their
        float32 rounding and clipping."""
        return self.arms.YM[0].copy()

    @property
    def true_signals(self) -> np.ndarray:
        """The plant's true signals at the current sample in float64 (layout ``Y_*``): what
        :func:`flexarm.simulate` logs, and what the reward and the endings read."""
        return self.arms.Y[0].copy()

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.arms.reset(self.np_random, (0,), options)
        self._ended = False
        if self.render_mode == "human":
            self.render()
        return self.arms.OBS[0].copy(), {"plant": self.arms.plants[0]}

    def step(self, action):
        if self._ended is not False:
            raise ResetNeeded("step() before reset()" if self._ended is None else
                              "step() after the episode ended: call reset() first")
        arms = self.arms
        arms.step(_action(action, (1,)), arms.ALL)
        flags = int(arms.FLAGS[0])
        tc = float(arms.MA[0, A_TCONTACT])
        info = {"contact_time": None if tc != tc else tc}  # None before the first contact
        terminated = truncated = False
        if flags:
            self._ended = True
            truncated = flags == _END
            terminated = not truncated
            info.update(arms.episode_info(0))
        if self.render_mode == "human":
            self.render()
        return arms.OBS[0].copy(), float(arms.REWARD[0]), terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: give render_mode='rgb_array' "
                            "or 'human' to the constructor")
            return None

        if self._drawing is None:
            self._drawing = ArmDrawing(self.arms, human=self.render_mode == "human")
        return self._drawing.draw(0)

    def close(self):
        if self._drawing is not None:
            self._drawing.close()
            self._drawing = None


class FlexarmVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` arms of one scenario stepped in one compiled call.

    Takes :class:`FlexarmEnv`'s arguments, and ``autoreset_mode``: Gymnasium's
    next-step (default), same-step (``info["final_obs"]``, ``info["final_info"]``) or
    disabled (reset ended arms with ``reset(options={"reset_mask": mask})``; stepping an
    ended arm raises). Each arm is drawn as :class:`FlexarmEnv` draws one, every arm from
    the one generator seeded by ``reset(seed=...)``; an episode's end reports its
    ``termination`` and ``episode_metrics``.
    """

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.NEXT_STEP,
                                "render_modes": []}

    def __init__(self, num_envs: int = 1, scenario="paper-08", *, overrides=None,
                 randomize=None, autoreset_mode=AutoresetMode.NEXT_STEP, **task):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or not 1 <= num_envs <= 1_000_000:
            raise ParameterError(f"num_envs = {num_envs!r}: valid range 1 ≤ num_envs ≤ "
                                 "1000000 (an integer)")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ParameterError(f"autoreset_mode = {autoreset_mode!r}: valid modes are "
                                 f"{[m.value for m in AutoresetMode]}") from None
        self.num_envs = int(num_envs)
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.autoreset_mode = mode
        self.arms = Arms(self.num_envs, resolve(scenario, overrides), Task(**task), randomize)
        self.single_observation_space, self.single_action_space = _spaces(self.arms)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space,
                                                              self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space,
                                                         self.num_envs)
        self._ended = None  # None: never reset; else the arms whose episode ended
        self._shape = (self.num_envs, 1)

    @property
    def settings(self):
        return self.arms.settings

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            rows = range(self.num_envs)
            self._ended = np.zeros(self.num_envs, dtype=np.bool_)
        else:
            if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                    and mask.shape == (self.num_envs,) and mask.any()):
                raise ParameterError(
                    f"options['reset_mask'] = {mask!r}: need a numpy bool array of shape "
                    f"({self.num_envs},) with at least one True")
            if self._ended is None:
                raise ResetNeeded("reset(options={'reset_mask': ...}) before a first reset()")
            rows = np.flatnonzero(mask)
            self._ended[mask] = False
        self.arms.reset(self.np_random, rows, options)
        return self.arms.OBS.copy(), {}

    def step(self, actions):
        if self._ended is None:
            raise ResetNeeded("step() before reset()")
        arms = self.arms
        a = _action(actions, self._shape)
        ended = self._ended
        active = arms.ALL
        if ended.any():
            if self.autoreset_mode is AutoresetMode.DISABLED:
                raise ResetNeeded(f"step() of arms {np.flatnonzero(ended).tolist()} after "
                                  "their episode ended: reset them with reset(options="
                                  "{'reset_mask': mask})")
            rows = np.flatnonzero(ended)  # next-step autoreset: these are reset, not stepped
            arms.reset(self.np_random, rows)
            active = ~ended
        arms.step(a, active)
        obs = arms.OBS.copy()
        reward = arms.REWARD.copy()
        flags = arms.FLAGS
        truncated = flags == _END
        terminated = (flags != 0) & ~truncated
        done = flags != 0
        if active is not arms.ALL:
            reward[~active] = 0.0
        info: dict = {}
        if done.any():
            rows = np.flatnonzero(done)
            if self.autoreset_mode is AutoresetMode.SAME_STEP:
                for i in rows:
                    info = self._add_info(info, {"final_obs": obs[i].copy(),
                                                 "final_info": arms.episode_info(i)}, i)
                arms.reset(self.np_random, rows)
                obs[rows] = arms.OBS[rows]
            else:
                for i in rows:
                    info = self._add_info(info, arms.episode_info(i), i)
                self._ended = done.copy()
        elif ended.any():
            self._ended = np.zeros(self.num_envs, dtype=np.bool_)
        return obs, reward, terminated, truncated, info

