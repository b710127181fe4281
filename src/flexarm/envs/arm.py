"""The flexible arm touching the surface as a Gymnasium environment, one and N at a time.

One step is one sample (T = 1 ms by default): the action, a voltage, is held over the
sample (zero-order hold, the engine's convention) while the plant — the same compiled
lumped model and located events as :func:`flexarm.simulate` — advances. Observations are
the measurement vector (``flexarm.plant.layout.MEASUREMENTS``), the time and θd(t).

Reward (per step, dimensionless): before the first contact −((θd − θt)/1°)², the paper's
free-motion tracking term of eq. (54); after it −((F_d − F_e)/1 N)², its force term. Both
are scaled by T/t_f, so a whole episode's reward is −(e_p² + e_f²)-like (windows apart).
An episode terminates when the arm diverges (non-finite state or |angle| beyond
``SimSettings.divergence_angle``) and is truncated at t_f.

``reset(seed=..., options=...)`` draws the true contact ratio λ, the surface angle θe and
relative changes of the tip mass and the motor's J and v uniformly from the ranges in
``options`` (defaults: no randomisation) — a seeded :class:`numpy.random.Generator`, so the
same seed gives the same arm.
"""

from __future__ import annotations

import math
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .._jit import njit
from ..control.trajectory import NTRAJ, PaperTrajectory, trajectory
from ..errors import ParameterError
from ..params import InitialState, SimSettings, plant_preset
from ..plant.layout import MEASUREMENTS, NY, Y_FE, Y_THT
from ..plant.model import initial_state, plant_vector
from ..sim import _advance as adv
from ..sim.engine import choose_substeps

#: observation: the measurement vector, then t and θd(t)
OBS_NAMES = (*(n for n, _ in MEASUREMENTS), "time", "theta_d")
NOBS = len(OBS_NAMES)
#: the ranges ``reset(options=...)`` understands (each a (low, high) pair)
OPTION_KEYS = ("contact_ratio", "surface_angle_deg", "tip_mass_rel", "inertia_rel",
               "viscous_friction_rel")
MAX_EVENTS_PER_STEP = 64


@njit(cache=True)
def _step_arms(P, X, MODE, U, T, t0, NSUB, TRAJ, F_D, OBS, REWARD, TCONTACT, FAILED, scale):
    """Advance arm i of N over one sample with voltage U[i]; fill OBS[i], REWARD[i].

    The lumped model's compiled advance, one call for all arms (the vector env).
    """
    ev_t = np.zeros(MAX_EVENTS_PER_STEP + 2)
    ev_code = np.zeros(MAX_EVENTS_PER_STEP + 2, dtype=np.int64)
    ev_x = np.zeros(0)
    n_ev = np.zeros(2, dtype=np.int64)
    y = np.zeros(NY)
    for i in range(P.shape[0]):
        p = P[i]
        x = adv.load(X[i])
        contact = MODE[i, 0]
        slip = MODE[i, 1]
        C = adv.model.consts(p, U[i])
        slip = adv.model.input_jump(x, contact, slip, C, adv.model.link(x, contact, C))
        n_ev[0] = 0
        n_ev[1] = 0
        x, contact, slip, aux, rc = adv.advance_c(x, contact, slip, C, t0, T, NSUB[i], ev_t,
                                                  ev_code, ev_x, n_ev, MAX_EVENTS_PER_STEP)
        for j in range(n_ev[0]):
            if ev_code[j] == 0 and math.isnan(TCONTACT[i]):
                TCONTACT[i] = ev_t[j]
        FAILED[i] = rc
        for j in range(len(x)):
            X[i, j] = x[j]
        MODE[i, 0] = contact
        MODE[i, 1] = slip
        adv.model.measure(x, contact, slip, C, aux, y)
        t = t0 + T
        thd = trajectory(TRAJ, t)[0]
        for j in range(NY):
            OBS[i, j] = y[j]
        OBS[i, NY] = t
        OBS[i, NY + 1] = thd
        if math.isnan(TCONTACT[i]):
            d = (thd - y[Y_THT]) * (180.0 / math.pi)
        else:
            d = F_D - y[Y_FE]
        REWARD[i] = -d * d * scale
    return 0


class _Arms:
    """N arms' flat state, built from the options of a reset (shared by both envs)."""

    def __init__(self, n, settings, desired_force, trajectory_spec):
        self.n = n
        self.settings = settings
        self.F_d = float(desired_force)
        self.traj = np.ascontiguousarray(trajectory_spec.vector(), dtype=float)
        assert self.traj.shape == (NTRAJ,)

    def reset(self, rng, options):
        options = dict(options or {})
        bad = sorted(set(options) - set(OPTION_KEYS))
        if bad:
            raise ParameterError(f"reset options {bad}: valid keys are {list(OPTION_KEYS)}, "
                                 "each a (low, high) range")
        plants = []
        for _ in range(self.n):
            draw = {}
            for key in OPTION_KEYS:
                if key in options:
                    lo, hi = options[key]
                    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                        raise ParameterError(f"reset option {key} = {options[key]!r}: need a "
                                             "finite range low ≤ high")
                    draw[key] = float(rng.uniform(lo, hi))
            base = plant_preset("paper", contact_ratio=draw.get("contact_ratio", 0.8))
            env = dict(base.environment.model_dump())
            if "surface_angle_deg" in draw:
                env["surface_angle"] = math.radians(draw["surface_angle_deg"])
            motor = dict(base.motor.model_dump())
            motor["inertia"] *= 1.0 + draw.get("inertia_rel", 0.0)
            motor["viscous_friction"] *= 1.0 + draw.get("viscous_friction_rel", 0.0)
            link = dict(base.link.model_dump())
            link["tip_mass"] *= 1.0 + draw.get("tip_mass_rel", 0.0)
            plants.append(base.replace(environment=env, motor=motor, link=link))
        self.plants = plants
        self.P = np.stack([plant_vector(pl) for pl in plants])
        self.X = np.stack([initial_state(p, InitialState()) for p in self.P])
        self.MODE = np.zeros((self.n, 2), dtype=np.int64)
        for i in range(self.n):
            adv.initial_mode(self.X[i], self.P[i], self.MODE[i])
        self.NSUB = np.array([choose_substeps(p, self.settings) for p in self.P], dtype=np.int64)
        self.k = 0
        self.TCONTACT = np.full(self.n, np.nan)
        self.FAILED = np.zeros(self.n, dtype=np.int64)
        obs = np.zeros((self.n, NOBS))
        y = np.zeros(NY)
        for i in range(self.n):
            adv.outputs(self.X[i], self.MODE[i], self.P[i], y)
            obs[i, :NY] = y
            obs[i, NY + 1] = trajectory(self.traj, 0.0)[0]
        return obs

    def step(self, action):
        u = np.asarray(action, dtype=float).reshape(self.n)
        usat = self.settings_usat
        if not np.all(np.isfinite(u)) or np.any(np.abs(u) > usat):
            raise ParameterError(f"action = {u.tolist()!r}: must be finite voltages within "
                                 f"[-{usat:g}, {usat:g}] V")
        T = self.settings.sample_time
        obs = np.zeros((self.n, NOBS))
        reward = np.zeros(self.n)
        _step_arms(self.P, self.X, self.MODE, u, T, self.k * T, self.NSUB, self.traj,
                   self.F_d, obs, reward, self.TCONTACT,
                   self.FAILED, T / self.settings.duration)
        self.k += 1
        div = self.settings.divergence_angle
        angles = obs[:, [0, 2, 4]]
        terminated = ((~np.all(np.isfinite(obs), axis=1)) | np.any(np.abs(angles) > div, axis=1)
                      | (self.FAILED != 0))
        truncated = np.full(self.n, self.k >= self.settings.n_ticks)
        return obs, reward, terminated, truncated

    @property
    def settings_usat(self) -> float:
        return float(self.plants[0].motor.saturation_voltage)


def _spaces(settings):
    """Observation bounds: angles within the divergence bound, rates within it per sample,
    force and torque within ±1e6, the flags and the time within their ranges."""
    div, T = settings.divergence_angle, settings.sample_time
    big = 1e6
    high = np.array([div, div / T, div, div / T, div, div / T, big, big, 1.0, 1.0,
                     settings.duration + T, div])
    low = -high
    low[8], low[10] = 0.0, 0.0
    obs = spaces.Box(low, high, dtype=np.float64)
    usat = plant_preset("paper").motor.saturation_voltage
    act = spaces.Box(-usat, usat, shape=(1,), dtype=np.float64)
    return obs, act


class FlexarmEnv(gym.Env):
    """One arm: observation :data:`OBS_NAMES`, action the voltage (Box, ±10 V)."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, settings: SimSettings | None = None, desired_force: float = 20.0,
                 trajectory_spec=None):
        self.settings = settings or SimSettings()
        self._arms = _Arms(1, self.settings, desired_force, trajectory_spec or PaperTrajectory())
        self.observation_space, self.action_space = _spaces(self.settings)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs = self._arms.reset(self.np_random, options)
        return obs[0], {"plant": self._arms.plants[0]}

    def step(self, action):
        obs, reward, term, trunc = self._arms.step(np.asarray(action, dtype=float).reshape(1))
        tc = float(self._arms.TCONTACT[0])
        info = {"contact_time": tc if math.isfinite(tc) else None}  # None: not yet touched
        return obs[0], float(reward[0]), bool(term[0]), bool(trunc[0]), info


class FlexarmVectorEnv(gym.vector.VectorEnv):
    """N arms stepped in one compiled call (the lumped model); each arm is drawn by
    ``reset`` as :class:`FlexarmEnv` draws one, from one seeded generator."""

    metadata: ClassVar[dict] = {"autoreset_mode": gym.vector.AutoresetMode.DISABLED}

    def __init__(self, num_envs: int, settings: SimSettings | None = None,
                 desired_force: float = 20.0, trajectory_spec=None):
        if num_envs < 1:
            raise ParameterError(f"num_envs = {num_envs!r}: need ≥ 1")
        self.num_envs = int(num_envs)
        self.settings = settings or SimSettings()
        self._arms = _Arms(self.num_envs, self.settings, desired_force,
                           trajectory_spec or PaperTrajectory())
        self.single_observation_space, self.single_action_space = _spaces(self.settings)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space,
                                                              self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space,
                                                         self.num_envs)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs = self._arms.reset(self.np_random, options)
        return obs, {}

    def step(self, actions):
        obs, reward, term, trunc = self._arms.step(actions)
        return obs, reward, term, trunc, {}
