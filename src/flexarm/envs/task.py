"""The task an environment poses: its period and length, action form, reward, endings,
and the physical range of what it observes.

**Reward** (per step, computed by :func:`flexarm.envs._step.step_arms` on the state after
the step at t = (k + 1)·T): the negative of a cost *rate* [1/s] times the period T, so
that a return is minus the cost integrated over the time simulated — the same per second
whatever the period or the episode length::

    before the first contact   rate = tracking_weight · ((θd − θt) / 1°)²       (eq. 54's e_p)
    after it                   rate = force_weight · ((F_d − F_e) / F_d)²       (eq. 54's e_f)

The defaults balance the two terms at the task verdict's tolerances
(:mod:`flexarm.analysis.verdict`): a 2° tracking error and a force error of 10 % of F_d
each cost 1 per second. An episode that terminates early also pays
``termination_cost`` (default: ``force_weight``, the rate of a force of zero) for every
second left to the episode length, so ending an episode is never cheaper than staying.

**Endings** (:data:`flexarm.envs._step.END_NAMES`, each optional but the first):
terminated when an observation is non-finite or leaves its physical range (below), or a
period has more than ``max_events_per_tick`` mode switches; when the tip angle θt leaves
``workspace_deg``; when the arm, after its first contact, stays out of contact for more
than ``max_contact_loss`` seconds. Truncated at the episode length.

**Observation range** (:func:`observation_bounds`): angles within ±π rad (a half turn);
rates within ±10 × the motor's no-load speed K·u_sat/(v·n) (eq. 15 in steady state); the
force within ±2 × the stall force K·n·u_sat/(λl) (the motor's full torque held at the
contact point) and the coupling torque within ±2 × the stall torque K·n·u_sat — each at
the extreme of the randomisation ranges; the contact flag in [0, 1], the slip in [−1, 1],
the time in [0, t_f] and θd within ±π.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from .._validation import Frozen
from ..plant.layout import MEASUREMENTS, NY, Y_CONTACT, Y_DTHC, Y_DTHM, Y_DTHT, Y_FE, Y_GL
from ..plant.layout import Y_SLIP, Y_THC, Y_THM, Y_THT

#: the observation: the measurement vector (flexarm.plant.layout.MEASUREMENTS), t and θd(t)
OBS_NAMES = (*(n for n, _ in MEASUREMENTS), "time", "theta_d")
OBS_UNITS = (*(u for _, u in MEASUREMENTS), "s", "rad")
NOBS = len(OBS_NAMES)
OBS_TIME, OBS_THETA_D = NY, NY + 1
#: the margins of the observation range over the physical scales (module docstring)
RATE_MARGIN = 10.0
LOAD_MARGIN = 2.0
#: an action this far past ±1 (relative) is float rounding: clipped to ±1, not refused
ACTION_TOLERANCE = 1e-6


class Task(Frozen):
    """The environment's task: period, length, action form, reward weights and endings."""

    control_period: float | None = Field(
        None, gt=0, le=1.0, description="T, seconds per step (None: the scenario's "
        "sim.sample_time) [s]")
    episode_length: float | None = Field(
        None, gt=0, le=1e5, description="t_f, seconds per episode, a whole number of periods "
        "(None: the scenario's sim.duration) [s]")
    action: Literal["normalized", "voltage"] = Field(
        "normalized", description="normalized: a ∈ [−1, 1] is the voltage a·u_sat; voltage: "
        "the voltage itself, in [−u_sat, u_sat] [V]")
    tracking_weight: float = Field(0.25, ge=0, description="cost rate of a 1° tracking "
                                   "error before the first contact [1/s]")
    force_weight: float = Field(100.0, ge=0, description="cost rate of a force error of F_d "
                                "after the first contact [1/s]")
    termination_cost: float | None = Field(
        None, ge=0, description="cost rate charged for the time left when an episode "
        "terminates early (None: force_weight) [1/s]")
    workspace_deg: tuple[float, float] | None = Field(
        (-90.0, 90.0), description="terminate when θt leaves [low, high] (None: never) [deg]")
    max_contact_loss: float | None = Field(
        None, gt=0, description="terminate when out of contact, after the first, longer "
        "than this (None: never) [s]")
    sensor_noise: Literal["scenario", "episode"] = Field(
        "scenario", description="the Γ_l noise of an episode (sensors.torque_noise_std > 0): "
        "the scenario's seeded sequence (sensors.seed; every episode measures as "
        "simulate(scenario) does), or a fresh seed per episode from the environment's "
        "generator (drawn after the parameters)")
    terminate_on_divergence: bool = Field(
        True, description="terminate when an observation leaves its physical range "
        "(non-finite values always terminate)")

    @model_validator(mode="after")
    def _workspace_ordered(self):
        ws = self.workspace_deg
        if ws is not None and not (-180.0 <= ws[0] < ws[1] <= 180.0):
            raise ValueError(f"workspace_deg = {ws!r}: valid range −180 ≤ low < high ≤ 180")
        return self

    @property
    def termination_rate(self) -> float:
        return self.force_weight if self.termination_cost is None else self.termination_cost


def observation_bounds(plant, lam_min: float, viscous_min: float, t_f: float):
    """(low, high) of the observation (module docstring), float64, for ``plant``'s motor,
    the smallest contact ratio ``lam_min`` and motor viscous friction ``viscous_min`` the
    randomisation can draw."""
    m = plant.motor
    stall_torque = m.torque_constant * m.gear_ratio * m.saturation_voltage
    rate = RATE_MARGIN * m.torque_constant * m.saturation_voltage / (viscous_min * m.gear_ratio)
    high = np.zeros(NOBS)
    low = np.zeros(NOBS)
    for j in (Y_THM, Y_THT, Y_THC, OBS_THETA_D):
        high[j] = math.pi
    for j in (Y_DTHM, Y_DTHT, Y_DTHC):
        high[j] = rate
    high[Y_FE] = LOAD_MARGIN * stall_torque / (lam_min * plant.link.length)
    high[Y_GL] = LOAD_MARGIN * stall_torque
    low[:] = -high
    low[Y_CONTACT], high[Y_CONTACT] = 0.0, 1.0
    low[Y_SLIP], high[Y_SLIP] = -1.0, 1.0
    low[OBS_TIME], high[OBS_TIME] = 0.0, t_f
    return low, high
