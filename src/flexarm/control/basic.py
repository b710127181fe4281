"""Simple compiled controllers: held voltage, tick counter (engine tests) and PD on θm.

A compiled controller is a ``step(k, t, y, cp, cs, out) -> u`` function: sample
index k, time t = k·T, measurement vector y (:mod:`flexarm.plant.layout`, Y_*),
its parameter vector cp, its state vector cs (updated in place) and a row ``out``
for its logged internals. It returns the commanded voltage (before saturation).
"""

from __future__ import annotations

from .._jit import INLINE_IN_LANES, njit
from ..plant.layout import Y_DTHM, Y_THM
from .trajectory import NTRAJ, trajectory

# PD parameter vector: [kp, kd, trajectory(NTRAJ)]
PD_KP = 0
PD_KD = 1
PD_TRAJ = 2
PD_NP = 2 + NTRAJ


@njit(cache=True, inline=INLINE_IN_LANES)
def hold_step(k, t, y, cp, cs, out):
    """u = cp[0] at every sample."""
    return cp[0]


@njit(cache=True, inline=INLINE_IN_LANES)
def tick_step(k, t, y, cp, cs, out):
    """u_k = cp[0]·k: the sample-and-hold convention test."""
    return cp[0] * k


@njit(cache=True, inline=INLINE_IN_LANES)
def pd_step(k, t, y, cp, cs, out):
    """u = k_p (θd − θm) + k_d (θ̇d − θ̇m) on the motor angle."""
    thd, dthd, ddthd = trajectory(cp[PD_TRAJ:PD_TRAJ + NTRAJ], t)
    e = thd - y[Y_THM]
    out[0] = thd
    out[1] = e
    return cp[PD_KP] * e + cp[PD_KD] * (dthd - y[Y_DTHM])
