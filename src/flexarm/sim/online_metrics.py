"""Metrics accumulated inside the kernel, sample by sample (for batches without traces).

Exactly the definitions of :mod:`flexarm.analysis.metrics` (eqs. 54–55 with inclusive
windows, true tip angle and force, applied voltage); the single-run path computes
both, and tests hold them equal.

Config vector ``mc``: see M_* below; accumulator vector ``ma``: A_*.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..control.trajectory import NTRAJ, trajectory
from ..plant.layout import EV_CONTACT, EV_SEPARATION, Y_FE, Y_THT

M_TC, M_TP, M_TF, M_FD, M_LAM, M_LAM_INDEX, M_USAT = range(7)
M_TRAJ = 7
NMC = M_TRAJ + NTRAJ

(A_POS, A_FORCE, A_U, A_UMAX, A_NSAT, A_TCONTACT, A_NSEP, A_FFINAL, A_LAMFINAL, A_SETTLE,
 A_FREEMAX, A_NSAMPLES) = range(12)
NMA = 12

_G = 180.0 / math.pi
LAMBDA_SETTLE_TOL = 0.01


@njit(cache=True)
def metrics_reset(ma):
    for i in range(NMA):
        ma[i] = 0.0
    ma[A_TCONTACT] = np.nan
    ma[A_SETTLE] = 0.0
    ma[A_LAMFINAL] = np.nan


@njit(cache=True, inline="always")
def metrics_events(ma, ev_t, ev_code, i0, i1):
    """Fold the events ev[i0:i1] into the accumulator."""
    for i in range(i0, i1):
        if ev_code[i] == EV_CONTACT and np.isnan(ma[A_TCONTACT]):
            ma[A_TCONTACT] = ev_t[i]
        elif ev_code[i] == EV_SEPARATION:
            ma[A_NSEP] += 1.0


@njit(cache=True, inline="always")
def metrics_sample(ma, mc, k, t, T, y, u, ua, internals_row, is_last_tick):
    """Accumulate sample k (plant y at t_k, command u_k, applied ua)."""
    tol = 1e-6 * T
    thd, dthd, ddthd = trajectory(mc[M_TRAJ:M_TRAJ + NTRAJ], t)
    track = (thd - y[Y_THT]) * _G
    if t <= mc[M_TC] + tol:
        ma[A_POS] += track * track
    if t >= mc[M_TP] - tol and t <= mc[M_TF] + tol:
        df = mc[M_FD] - y[Y_FE]
        ma[A_FORCE] += df * df
    if t <= mc[M_TF] + tol:
        ma[A_U] += ua * ua
    ma[A_UMAX] = max(ma[A_UMAX], abs(ua))
    if t < mc[M_TF] - tol and abs(u) >= mc[M_USAT]:
        ma[A_NSAT] += 1.0
    if np.isnan(ma[A_TCONTACT]) or t < ma[A_TCONTACT]:
        ma[A_FREEMAX] = max(ma[A_FREEMAX], abs(track))
    ma[A_FFINAL] = y[Y_FE]
    li = int(mc[M_LAM_INDEX])
    if li >= 0:
        lam = internals_row[li]
        ma[A_LAMFINAL] = lam
        if abs(lam - mc[M_LAM]) > LAMBDA_SETTLE_TOL:
            ma[A_SETTLE] = (k + 1) * T  # settled, at the earliest, from the next sample on
    ma[A_NSAMPLES] += 1.0
