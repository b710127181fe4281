"""A policy trained on the environment as a flexarm Python controller.

``PolicyController(policy, env)`` runs ``policy`` (any callable observation → action, e.g.
``lambda obs: model.predict(obs, deterministic=True)[0]`` of SB3) inside
:func:`flexarm.simulate` (``method="python"``): at every sample it builds the observation
the environment would (the measurement vector, t and θd(t), float32, clipped into the
observation space) and turns the action into volts as the environment does. Simulated at
the environment's period (:func:`simulate_policy`), it gives the run the environment gives,
with everything flexarm reports on a run (traces, the paper's metrics, the verdict).
"""

from __future__ import annotations

import numpy as np

from ..control.trajectory import PaperTrajectory, trajectory
from ..errors import ParameterError
from ..io.scenario import run_options
from ..plant.layout import NY
from ..sim.engine import simulate
from .task import ACTION_TOLERANCE, NOBS, OBS_THETA_D, OBS_TIME


class PolicyController:
    """``policy`` (observation → action of ``env``'s action space) as a Python controller."""

    def __init__(self, policy, env, label: str = "policy"):
        arms = env.unwrapped.arms
        self.policy = policy
        self.label = label  # its name in flexarm.compare
        self.traj = arms.traj
        self.low, self.high = arms.obs_low, arms.obs_high
        self.bound, self.scale = arms.action_bound, arms.action_scale
        self.obs = np.zeros(NOBS)
        # what flexarm's metrics read of a controller: F_d and θd (eq. 54)
        self.desired_force = arms.F_d
        self.trajectory = _trajectory_of(arms.scenario)

    def step(self, k, t, y):
        obs = self.obs
        obs[:NY] = y
        obs[OBS_TIME] = t
        obs[OBS_THETA_D] = trajectory(self.traj, t)[0]
        a = float(np.asarray(self.policy(np.clip(obs, self.low, self.high)
                                         .astype(np.float32))).reshape(-1)[0])
        b = self.bound
        if not abs(a) <= b * (1.0 + ACTION_TOLERANCE):
            raise ParameterError(f"policy action at t = {t:g} s = {a!r}: must be within "
                                 f"[{-b:g}, {b:g}]")
        return min(max(a, -b), b) * self.scale


def simulate_policy(policy, env, plant=None, *, method: str = "python"):
    """Simulate ``policy`` as a controller of ``env``'s arm (``plant``, default the
    scenario's) at the environment's period and episode length: a
    :class:`~flexarm.sim.result.SimulationResult` with the scenario's initial state and
    metric windows."""
    arms = env.unwrapped.arms
    s = arms.scenario
    return simulate(s.plant if plant is None else plant, PolicyController(policy, env),
                    arms.settings, method=method, **run_options(s))


def _trajectory_of(scenario):
    return getattr(scenario.controller, "trajectory", None) or PaperTrajectory()
