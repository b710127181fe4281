"""Baseline: position-based impedance control on the motor angle, rigid link, contact at the tip.

The classic position-based (admittance) impedance scheme (Hogan 1985; Siciliano & Villani,
*Robot Force Control*, 1999, §3.3; the same structure as the paper's Block II) designed on
a **rigid** model of the arm with the contact **at the tip** (λ = 1): what ignoring the
link's flexibility and the unknown contact point λ costs.

* target impedance, eq. (20) of the paper driven by the measured force F_e:
  k_m ε̈ + k_d ε̇ + k_p ε = F_e, k_d = r_d k_p, k_m = r_m k_p
* k_p from eq. (23) at λ = 1 (contact at the tip of a rigid link):
  k_p = F_d k_e l / (k_e l (θd* − θe) − F_d)  — the stiffness that settles at F_d on the
  rigid model (θd* the final desired angle, θe, k_e, l of the design model)
* reference θr = θd − ε (θ̇r, θ̈r alike)
* inner loop: computed torque on the rigid model, eq. (18) with Γ_l = l F_e:
  I = J n² + m l², u = (I (θ̈r + 2ζω ė + ω² e) + v n² θ̇m + l F_e) / (K n),
  e = θr − θm, ė = θ̇r − θ̇m

ε is advanced one sample with F_e held (RK4, :func:`flexarm.control.impedance.impedance_advance`),
so the state at t_k depends only on samples before t_k.

Tuning (a fair baseline): the target impedance has the paper's ratios (r_d = 1/3 s,
r_m = 1/100 s², Table II) and its design rule (eq. 23) — the force it settles at is that
design's; the inner loop's job is tracking, so ω, ζ were chosen by a grid search on
paper-08's design plant (ω ∈ {2, 3, 5, 10, 20, 40} rad/s × ζ ∈ {0.7, 1}) minimising e_p,
feasible only if the run completes with at most 10 % at ±u_sat with ideal and with
realistic sensors (``scripts/tune_baselines.py``). A softer inner loop (ω = 2 rad/s)
happens to press harder (14 N instead of 10 N at λ = 0.8) at 6× the tracking error.
It reads the true contact force F_e (a force sensor at the contact point).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from .._jit import njit
from ..params import PlantParams, preset_table
from ..plant.layout import Y_DTHM, Y_FE, Y_THM
from .base import CompiledController, Internal
from .impedance import check_target_stiffness, impedance_accel, impedance_advance, target_stiffness
from .task import ImpedanceTask
from .trajectory import NTRAJ, trajectory

# parameter vector: [T, I, v n², K n, l, k_p, r_d, r_m, ω, ζ, trajectory(NTRAJ)]
RI_T, RI_I, RI_VN2, RI_KN, RI_L, RI_KP, RI_RD, RI_RM, RI_W, RI_Z = range(10)
RI_TRAJ = 10
RI_NP = RI_TRAJ + NTRAJ
# state vector: [ε, ε̇]
RS_EPS, RS_DEPS = 0, 1

_PAPER = preset_table("paper")


@njit(cache=True)
def rigid_impedance_step(k, t, y, cp, cs, out):
    """One sample: target impedance (20) at λ = 1, then rigid computed torque (18)."""
    thd, dthd, ddthd = trajectory(cp[RI_TRAJ:RI_TRAJ + NTRAJ], t)
    force = y[Y_FE]
    kp = cp[RI_KP]
    eps = cs[RS_EPS]
    deps = cs[RS_DEPS]
    ddeps = impedance_accel(eps, deps, force, kp, cp[RI_RD], cp[RI_RM])
    thr = thd - eps
    dthr = dthd - deps
    ddthr = ddthd - ddeps
    e = thr - y[Y_THM]
    de = dthr - y[Y_DTHM]
    w = cp[RI_W]
    v = ddthr + 2.0 * cp[RI_Z] * w * de + w * w * e
    u = (cp[RI_I] * v + cp[RI_VN2] * y[Y_DTHM] + cp[RI_L] * force) / cp[RI_KN]
    cs[RS_EPS], cs[RS_DEPS] = impedance_advance(eps, deps, force, kp, cp[RI_RD], cp[RI_RM],
                                                cp[RI_T], 1)
    logged = (thd, thr, eps, e, force)  # the internals, in order
    for i in range(len(logged)):
        out[i] = logged[i]
    return u


class RigidImpedance(ImpedanceTask, CompiledController):
    """Position-based impedance on θm designed on a rigid link touching at its tip."""

    step_function: ClassVar = rigid_impedance_step
    internals: ClassVar[tuple[Internal, ...]] = (
        Internal("theta_d", "rad", "desired angle θd, eq. (56)"),
        Internal("theta_ref", "rad", "reference angle θr = θd − ε"),
        Internal("epsilon", "rad", "impedance offset ε, eq. (20)"),
        Internal("error", "rad", "motor tracking error θr − θm"),
        Internal("force", "N", "measured contact force F_e"),
    )

    nominal: PlantParams = Field(description="design model (only J, v, n, K, l, m, k_e, θe read)")
    bandwidth: float = Field(10.0, gt=0, description="inner-loop natural frequency ω [rad/s]")
    damping: float = Field(0.7, gt=0, description="inner-loop damping ratio ζ")

    @model_validator(mode="after")
    def _positive_stiffness(self):
        en, li = self.nominal.environment, self.nominal.link
        check_target_stiffness(self.desired_force, en.stiffness, 1.0, li.length,
                               self.impedance_angle, en.surface_angle)
        return self

    @classmethod
    def for_plant(cls, plant: PlantParams, **params) -> RigidImpedance:
        return cls(nominal=plant, **params)

    def stiffness(self) -> float:
        """k_p of eq. (23) at λ = 1 [N/rad]."""
        en, li = self.nominal.environment, self.nominal.link
        return float(target_stiffness(self.desired_force, en.stiffness, 1.0, li.length,
                                      self.impedance_angle, en.surface_angle))

    def parameter_vector(self, plant, settings) -> np.ndarray:
        mo, li = self.nominal.motor, self.nominal.link
        n = mo.gear_ratio
        cp = np.zeros(RI_NP)
        cp[RI_T] = settings.sample_time
        cp[RI_I] = mo.inertia * n * n + li.tip_mass * li.length ** 2
        cp[RI_VN2] = mo.viscous_friction * n * n
        cp[RI_KN] = mo.torque_constant * n
        cp[RI_L] = li.length
        cp[RI_KP] = self.stiffness()
        cp[RI_RD], cp[RI_RM] = self.damping_ratio, self.mass_ratio
        cp[RI_W], cp[RI_Z] = self.bandwidth, self.damping
        cp[RI_TRAJ:] = self.trajectory.vector()
        return cp

    def initial_state(self, plant, settings) -> np.ndarray:
        return np.zeros(2)
