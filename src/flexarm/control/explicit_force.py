"""Baseline: explicit force control — PD tracking in free motion, PI on the measured force
with velocity damping after contact.

The classic explicit force loop (Volpe & Khosla, "A theoretical and experimental
investigation of explicit force control strategies for manipulators", IEEE TAC 38(11),
1993: proportional-integral force control with active damping; Siciliano & Villani 1999,
§4). On the motor voltage, with θm the motor angle and F_e the measured contact force:

* free motion (until F_e first exceeds F_on): u = k_p (θd − θm) + k_d (θ̇d − θ̇m)
* contact (latched from then on): u = U + k_f (F_d − F_e) − k_v θ̇m, with the integral
  U_{k+1} = clip(U_k + T k_i (F_d − F_e), ±U_max) (forward Euler, anti-windup clip),
  U at the switch = the last free-motion command (bumpless transfer)

Tuning (a fair baseline, ``scripts/tune_baselines.py``): on paper-08's design plant,
first k_p, k_d minimising e_p (k_p ∈ {200, …, 3200} V/rad, k_d/k_p ∈ {0.05, 0.1, 0.2} s),
then k_f, k_i, k_v minimising e_f (k_f ∈ {0.05, …, 2} V/N, k_i ∈ {0.5, …, 10} V/(N·s),
k_v ∈ {0, …, 10} V·s/rad); a point counts only if it completes with at most 10 % of the
run at ±u_sat both with ideal sensors and with a realistic encoder, differenced velocity and
a one-sample delay, and its cost is the worse of the two. The chosen gains sit at the
grid's upper edge: with an ideal, noise-free force sensor higher gains keep helping a
little. The loop needs no plant model, but it reads the true contact force (a sensor at the
contact point), which the paper's controller does not have.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from .._jit import njit
from .._scalar import clip
from ..params import preset_table
from ..plant.layout import Y_DTHM, Y_FE, Y_THM
from .base import CompiledController, Internal
from .task import ForceTask
from .trajectory import NTRAJ, trajectory

# parameter vector: [T, k_p, k_d, k_f, k_i, k_v, F_on, F_d, U_max, trajectory(NTRAJ)]
EF_T, EF_KP, EF_KD, EF_KF, EF_KI, EF_KV, EF_FON, EF_FD, EF_UMAX = range(9)
EF_TRAJ = 9
EF_NP = EF_TRAJ + NTRAJ
# state vector: [phase (0 free, 1 contact), integral U, last free-motion command]
ES_PHASE, ES_U, ES_ULAST = 0, 1, 2

_PAPER = preset_table("paper")


@njit(cache=True)
def explicit_force_step(k, t, y, cp, cs, out):
    """One sample of PD (free) / PI + damping (contact, latched)."""
    thd, dthd, _ = trajectory(cp[EF_TRAJ:EF_TRAJ + NTRAJ], t)
    force = y[Y_FE]
    if cs[ES_PHASE] == 0.0 and force > cp[EF_FON]:
        cs[ES_PHASE] = 1.0
        cs[ES_U] = cs[ES_ULAST]  # bumpless transfer
    ef = cp[EF_FD] - force
    if cs[ES_PHASE] == 0.0:
        u = cp[EF_KP] * (thd - y[Y_THM]) + cp[EF_KD] * (dthd - y[Y_DTHM])
        cs[ES_ULAST] = u
    else:
        u = cs[ES_U] + cp[EF_KF] * ef - cp[EF_KV] * y[Y_DTHM]
        umax = cp[EF_UMAX]
        cs[ES_U] = clip(cs[ES_U] + cp[EF_T] * cp[EF_KI] * ef, -umax, umax)
    logged = (thd, cs[ES_PHASE], ef, cs[ES_U])  # the internals, in order
    for i in range(len(logged)):
        out[i] = logged[i]
    return u


class ExplicitForce(ForceTask, CompiledController):
    """PD on θm in free motion; PI on the measured F_e with damping on θ̇m after contact."""

    step_function: ClassVar = explicit_force_step
    internals: ClassVar[tuple[Internal, ...]] = (
        Internal("theta_d", "rad", "desired angle θd, eq. (56)"),
        Internal("phase", "1", "0 free-motion PD, 1 force loop (latched)"),
        Internal("force_error", "N", "F_d − F_e"),
        Internal("force_integral", "V", "integral term U of the force loop"),
    )

    kp: float = Field(3200.0, ge=0, description="free-motion k_p [V/rad]")
    kd: float = Field(640.0, ge=0, description="free-motion k_d [V·s/rad]")
    kf: float = Field(2.0, ge=0, description="force gain k_f [V/N]")
    ki: float = Field(10.0, ge=0, description="force integral gain k_i [V/(N·s)]")
    kv: float = Field(5.0, ge=0, description="velocity damping k_v [V·s/rad]")
    contact_threshold: float = Field(0.5, gt=0, description="F_on: switch to the force loop [N]")
    integral_limit: float = Field(10.0, gt=0, description="anti-windup bound U_max [V]")

    def parameter_vector(self, plant, settings) -> np.ndarray:
        cp = np.zeros(EF_NP)
        cp[EF_T] = settings.sample_time
        cp[EF_KP], cp[EF_KD] = self.kp, self.kd
        cp[EF_KF], cp[EF_KI], cp[EF_KV] = self.kf, self.ki, self.kv
        cp[EF_FON], cp[EF_FD], cp[EF_UMAX] = (self.contact_threshold, self.desired_force,
                                              self.integral_limit)
        cp[EF_TRAJ:] = self.trajectory.vector()
        return cp

    def initial_state(self, plant, settings) -> np.ndarray:
        return np.zeros(3)
