"""N arms of one scenario as flat arrays: built from the scenario and the task, reset (all
or some, each drawn from the randomisation ranges) and stepped in one compiled call.

What both environments share; :mod:`flexarm.envs.arm` adds the Gymnasium interface.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.trajectory import trajectory
from ..errors import ParameterError
from ..io.scenario import scenario_of
from ..plant.layout import NY
from ..plant.model import initial_state, model_of, plant_vector, state_size
from ..sim._codegen import sampled_module
from ..sim._kernel import NLS
from ..sim._online_metrics import (
    A_TCONTACT,
    M_TRAJ,
    NMA,
    metrics_from_accumulator,
    metrics_reset,
)
from ..sim.engine import choose_substeps, metric_config, sensor_vectors
from . import _step
from .randomization import (
    ScenarioDraws,
    check_distributions,
    check_ranges,
    draw_plant,
    reference_vector,
)
from .task import ACTION_TOLERANCE, NOBS, OBS_THETA_D, Task, observation_bounds


def resolve(scenario, overrides=None):
    """The :class:`~flexarm.io.scenario.Scenario` of a name, a path or a Scenario (with
    ``overrides`` as ``--set``), checked for what an environment can run: any link model,
    any sensors, and F_d > 0 (the reward's unit)."""
    s = scenario_of(scenario, overrides)
    f_d = float(getattr(s.controller, "desired_force", 0.0) or 0.0)
    if not f_d > 0.0:
        raise ParameterError(f"scenario {s.name!r}: controller.desired_force = {f_d!r}: the "
                             "reward measures the force in units of F_d (valid range F_d > 0)")
    return s


def step_kernel(p: np.ndarray):
    """The compiled step of the environments (:mod:`flexarm.envs._step`) for plant vector
    ``p``'s link model: the instance over that model's one-sample code."""
    return sampled_module(_step, model_of(p), state_size(p))


class Arms:
    """``n`` arms of scenario ``s`` under ``task``, randomised by ``ranges``."""

    def __init__(self, n: int, s, task: Task, ranges):
        self.n = n
        self.scenario = s
        self.task = task
        T = s.sim.sample_time if task.control_period is None else task.control_period
        t_f = s.sim.duration if task.episode_length is None else task.episode_length
        try:
            self.settings = s.sim.replace(sample_time=T, duration=t_f)
        except ParameterError as exc:
            raise ParameterError(f"control_period = {T!r}, episode_length = {t_f!r}: {exc}"
                                 ) from None
        self.ranges = check_ranges(ranges, s, t_f, "randomize")
        self.draws = ScenarioDraws(s, check_distributions(ranges, s, "randomize"))
        self.F_d = float(s.controller.desired_force)
        self.traj = reference_vector(s)
        self.u_sat = float(s.plant.motor.saturation_voltage)
        lo_lam = self.ranges.get("contact_ratio", (s.plant.environment.contact_ratio,))[0]
        rel_v = self.ranges.get("viscous_friction_rel", (0.0,))[0]
        self.obs_low, self.obs_high = observation_bounds(
            s.plant, lo_lam, s.plant.motor.viscous_friction * (1.0 + rel_v), t_f)
        cfg = np.zeros(_step.NCFG)
        cfg[_step.C_T] = T
        cfg[_step.C_NTICKS] = self.settings.n_ticks
        normalized = task.action == "normalized"
        cfg[_step.C_ACTION_BOUND] = 1.0 if normalized else self.u_sat
        cfg[_step.C_ACTION_SCALE] = self.u_sat if normalized else 1.0
        cfg[_step.C_ACTION_TOL] = ACTION_TOLERANCE
        cfg[_step.C_W_TRACK] = task.tracking_weight
        cfg[_step.C_W_FORCE] = task.force_weight
        cfg[_step.C_TERM_COST] = task.termination_rate
        ws = task.workspace_deg
        cfg[_step.C_WS_LO] = -math.inf if ws is None else math.radians(ws[0])
        cfg[_step.C_WS_HI] = math.inf if ws is None else math.radians(ws[1])
        cfg[_step.C_MAX_LOSS] = math.inf if task.max_contact_loss is None \
            else task.max_contact_loss
        cfg[_step.C_DIVERGENCE] = 1.0 if task.terminate_on_divergence else 0.0
        cfg[_step.C_DIV_ANGLE] = self.settings.divergence_angle
        self.cfg = cfg
        self.max_ev = int(self.settings.max_events_per_tick)
        p0 = plant_vector(s.plant)
        self.nx = state_size(p0)
        self.kernel = step_kernel(p0)
        # the sensor model and the Γ_l noise of an episode: the scenario's (its seed), as
        # simulate(scenario) measures (flexarm.sim.engine.sensor_vectors)
        self.sp, self.noise = sensor_vectors(s.sensors, self.settings.n_ticks)
        # the arms' state (rows filled by reset)
        self.plants = [s.plant] * n
        self.P = np.zeros((n, p0.shape[0]))
        self.X = np.zeros((n, self.nx))
        self.MODE = np.zeros((n, 2), dtype=np.int64)
        self.UA = np.zeros(n)
        self.LS = np.zeros((n, NLS))
        self.Y = np.zeros((n, NY))
        self.YM = np.zeros((n, NY))
        self.SP = np.tile(self.sp, (n, 1))
        self.NOISE = np.tile(self.noise, (n, 1))
        self.K = np.zeros(n, dtype=np.int64)
        self.LASTC = np.full(n, np.nan)
        self.NSUB = np.ones(n, dtype=np.int64)
        self.MA = np.zeros((n, NMA))
        self.MC = np.zeros((n, metric_config(s.plant, self.P[0], s.controller, (),
                                             self.settings, (3.0, 4.5)).shape[0]))
        self.OBS = np.zeros((n, NOBS), dtype=np.float32)
        self.REWARD = np.zeros(n)
        self.FLAGS = np.zeros(n, dtype=np.int64)
        self.ALL = np.ones(n, dtype=np.bool_)

    @property
    def action_bound(self) -> float:
        """The action space's bound: 1 (normalized) or u_sat (voltage)."""
        return float(self.cfg[_step.C_ACTION_BOUND])

    @property
    def action_scale(self) -> float:
        """Volts per unit of action: u_sat (normalized) or 1 (voltage)."""
        return float(self.cfg[_step.C_ACTION_SCALE])

    def reset(self, rng: np.random.Generator, rows, options=None) -> None:
        """Draw and reset the arms at indices ``rows`` (in order); ``options`` overrides
        the ranges of this episode, key by key (:mod:`flexarm.envs.randomization`)."""
        s = self.scenario
        ranges, draws = self.ranges, self.draws
        if options:
            options = dict(options)
            ranges = {**ranges, **check_ranges(options, s, self.settings.duration,
                                               "reset option")}
            extra = check_distributions(options, s, "reset option")
            if extra:
                draws = ScenarioDraws(s, {**draws.dists, **extra})
        windows = (s.metrics.t_c, s.metrics.t_p)
        n_ticks = self.settings.n_ticks
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        for i in rows:
            si = draws(rng)  # the scenario's key paths, then the named ranges
            plant = draw_plant(si.plant, ranges, rng)
            p = plant_vector(plant)
            if state_size(p) != self.nx:
                raise ParameterError(f"the drawn plant has {state_size(p)} state slots, the "
                                     f"scenario's {self.nx}: a randomisation may not change "
                                     "the link model's state size")
            sensors = si.sensors
            if self.task.sensor_noise == "episode" and sensors.torque_noise_std > 0.0:
                sensors = sensors.replace(seed=int(rng.integers(0, 2**63)))
            if sensors is s.sensors:
                sp, noise = self.sp, self.noise
            else:
                sp, noise = sensor_vectors(sensors, n_ticks)
            self._set_sensors(i, sp, noise)
            self.plants[i] = plant
            self.P[i] = p
            self.X[i] = initial_state(p, si.initial)
            self.NSUB[i] = choose_substeps(p, self.settings)
            self.MC[i] = metric_config(plant, p, si.controller, (), self.settings, windows)
            metrics_reset(self.MA[i])
            self.K[i] = 0
            self.LASTC[i] = np.nan
            self.FLAGS[i] = 0
        self.kernel.reset_arms(rows, self.P, self.X, self.MODE, self.UA, self.LS, self.Y,
                               self.YM, self.SP, self.NOISE, self.settings.sample_time)
        for i in rows:
            self.OBS[i, :NY] = np.clip(self.YM[i], self.obs_low[:NY], self.obs_high[:NY])
            self.OBS[i, NY] = 0.0
            self.OBS[i, OBS_THETA_D] = _theta_d(self.MC[i, M_TRAJ:], 0.0)

    def _set_sensors(self, i: int, sp: np.ndarray, noise: np.ndarray) -> None:
        """Arm i's sensor vector and Γ_l noise sequence (the noise rows widened to a
        sequence's length the first time an arm has one: zeros add nothing, as none)."""
        self.SP[i] = sp
        if noise.size and self.NOISE.shape[1] != noise.size:
            self.NOISE = np.zeros((self.n, noise.size))
        if self.NOISE.shape[1]:
            self.NOISE[i] = noise if noise.size else 0.0

    def step(self, action, active) -> None:
        """One control period of the ``active`` arms with ``action`` (float64, shape (n,));
        a ParameterError names an action outside the action space."""
        bad = self.kernel.step_arms(self.P, self.X, self.MODE, self.UA, self.LS, self.Y,
                                    self.YM, self.K, self.LASTC, self.NSUB, self.SP,
                                    self.NOISE, self.MA, self.MC, active, action, self.cfg,
                                    self.obs_low, self.obs_high, self.OBS, self.REWARD,
                                    self.FLAGS, self.max_ev)
        if bad >= 0:
            scale = self.action_bound
            unit = "" if self.task.action == "normalized" else " V"
            raise ParameterError(
                f"action[{bad}] = {float(action[bad])!r}: must be a finite number within "
                f"[{-scale:g}, {scale:g}]{unit} (action = {self.task.action!r}; values within "
                f"{ACTION_TOLERANCE:g} of the bounds, relative, are clipped to them)")

    def contact_time(self, i: int) -> float:
        """The first contact of arm i [s], NaN before it."""
        return float(self.MA[i, A_TCONTACT])

    def episode_info(self, i: int) -> dict:
        """What an episode's end reports: why it ended and the paper's metrics (eq. 54–55,
        the keys of ``flexarm run --json``) of the samples so far."""
        flags = int(self.FLAGS[i])
        info = {"termination": tuple(name for bit, name in _step.END_NAMES if flags & bit),
                "episode_metrics": metrics_from_accumulator(self.MA[i], self.MC[i],
                                                            self.settings.sample_time)}
        if flags & (_step.END_DIVERGED | _step.END_FAILED):
            info["message"] = self.failure_message(i)
        return info

    def failure_message(self, i: int) -> str:
        """When and in which mode arm i diverged or failed, with its state (as
        :func:`flexarm.simulate`'s message says it)."""
        flags = int(self.FLAGS[i])
        what = "diverged" if flags & _step.END_DIVERGED else (
            f"failed (more than {self.max_ev} mode switches within one period)")
        contact, slip = (int(v) for v in self.MODE[i])
        mode = ("contact" if contact else "free") + ", " + {
            0: "motor stuck", 1: "motor slipping +", -1: "motor slipping −"}[slip]
        p = self.P[i]
        values = ", ".join(f"{n}={v:.6g}" for n, v in zip(
            model_of(p).state_names(p), self.X[i], strict=False))
        t = int(self.K[i]) * self.settings.sample_time
        return (f"{what} at t = {t:.6g} s in mode ({mode}): state {values} (non-finite, an "
                f"observation outside its range, or |angle| > "
                f"{self.settings.divergence_angle:g} rad)")


def _theta_d(traj, t):
    return trajectory(traj, t)[0]
