"""Metrics accumulated inside the kernel, sample by sample (for batches without traces).

The one implementation of the definitions in :mod:`flexarm.analysis.metrics` (eqs. 54–55
with inclusive windows, true tip angle and force, applied voltage): the kernel accumulates
them sample by sample (batches keep nothing else), and
:func:`flexarm.analysis.metrics.paper_metrics` runs the same accumulator over a logged run
with whatever windows it is asked for.

Config vector ``mc``: see M_* below; accumulator vector ``ma``: A_*.

``mc[M_TC]`` NaN means ``metrics.t_c = "contact"``: the position window of e_p ends at the
first contact event (the whole run when there is none), and the force window of e_f starts
at t_p or at that contact, whichever is later (at t_p when there is none). Force samples
after t_p but before any contact are held in ``A_FPEND`` and dropped when the contact
comes; with a fixed t_c that slot stays 0, so the numbers are those of the fixed windows,
bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import INLINE_IN_LANES, njit
from .._scalar import max2
from .._numba_internals import nrt_option
from ..control.trajectory import NTRAJ, trajectory
from ..plant.layout import EV_CONTACT, EV_SEPARATION, Y_FE, Y_THT
from .records import MetricSample

M_TC, M_TP, M_TF, M_FD, M_LAM, M_LAM_INDEX, M_USAT, M_TLAST = range(8)
M_TRAJ = 8
#: the force is judged over the run's last second (task verdicts): from t_f − this [s]
FORCE_WINDOW_S = 1.0
NMC = M_TRAJ + NTRAJ

(A_POS, A_FORCE, A_U, A_UMAX, A_NSAT, A_TCONTACT, A_NSEP, A_FFINAL, A_LAMFINAL, A_SETTLE,
 A_FREEMAX, A_NSAMPLES, A_NFREE, A_FLAST, A_FPEND) = range(15)
NMA = 15

#: the value of ``metrics.t_c`` that makes the windows follow the first contact
T_C_CONTACT = "contact"


def t_c_slot(t_c) -> float:
    """``mc[M_TC]`` of a window end t_c [s], or of ``"contact"`` (NaN: follow the contact)."""
    return math.nan if t_c == T_C_CONTACT else float(t_c)

_G = 180.0 / math.pi
LAMBDA_SETTLE_TOL = 0.01


@njit(cache=True)
def metrics_reset(ma):
    for i in range(NMA):
        ma[i] = 0.0
    ma[A_TCONTACT] = np.nan
    ma[A_SETTLE] = 0.0
    ma[A_LAMFINAL] = np.nan
    ma[A_FLAST] = np.nan


@njit(cache=True, inline="always")
def metrics_events(ma, ev_t, ev_code, i0, i1):
    """Fold the events ev[i0:i1] into the accumulator."""
    for i in range(i0, i1):
        if ev_code[i] == EV_CONTACT and np.isnan(ma[A_TCONTACT]):
            ma[A_TCONTACT] = ev_t[i]
        elif ev_code[i] == EV_SEPARATION:
            ma[A_NSEP] += 1.0


#: metrics_sample and metrics_tick allocate nothing: compiled without reference counting,
#: a call from a loop that counts (or not) counts nothing on the arrays it passes them
@njit(cache=True, inline=INLINE_IN_LANES, **nrt_option(False))
def metrics_sample(ma, mc, k, T, s):
    """Accumulate sample k, ``s`` (:class:`~flexarm.sim.records.MetricSample`: its time,
    desired and true tip angle θd, θt [rad], true force F_e [N], command u and applied ua
    [V], λ̂, NaN when the controller has none).

    Every slot is written once, as a select between its new and its old value (no store
    under a branch: the lockstep batch's lane loop stays vectorisable)."""
    t, thd, tht, fe, u, ua, lam = s
    tol = 1e-6 * T
    track = (thd - tht) * _G
    t_c, t_p, t_f, t_last, f_d, u_sat, lam_true = (mc[M_TC], mc[M_TP], mc[M_TF], mc[M_TLAST],
                                                  mc[M_FD], mc[M_USAT], mc[M_LAM])
    follow = np.isnan(t_c)  # t_c = "contact": the windows follow the first contact (eq. 54)
    t_contact = ma[A_TCONTACT]
    free = np.isnan(t_contact)
    in_pos = (free | (t <= t_contact + tol)) if follow else t <= t_c + tol
    in_force = (t >= t_p - tol) & (t <= t_f + tol)
    df = f_d - fe
    pos = ma[A_POS]
    ma[A_POS] = pos + track * track if in_pos else pos
    force = ma[A_FORCE]
    ma[A_FORCE] = force + df * df if in_force & (not (follow & free)) else force
    pend = ma[A_FPEND]
    # the samples after t_p but before the contact are held, then dropped at the contact
    pend = pend + df * df if in_force & follow & free else pend
    ma[A_FPEND] = 0.0 if follow & (not free) else pend
    err = abs(fe - f_d)
    flast = ma[A_FLAST]
    last = (t >= t_last - tol) & (t <= t_f + tol) & (np.isnan(flast) | (err > flast))
    ma[A_FLAST] = err if last else flast
    usum = ma[A_U]
    ma[A_U] = usum + ua * ua if t <= t_f + tol else usum
    ma[A_UMAX] = max2(ma[A_UMAX], abs(ua))
    nsat = ma[A_NSAT]
    ma[A_NSAT] = nsat + 1.0 if (t < t_f - tol) & (abs(u) >= u_sat) else nsat
    before = free | (t < t_contact)
    fmax = ma[A_FREEMAX]
    ma[A_FREEMAX] = max2(fmax, abs(track)) if before else fmax
    nfree = ma[A_NFREE]
    ma[A_NFREE] = nfree + 1.0 if before else nfree
    ma[A_FFINAL] = fe
    has_lam = not np.isnan(lam)
    lfin = ma[A_LAMFINAL]
    ma[A_LAMFINAL] = lam if has_lam else lfin
    settle = ma[A_SETTLE]
    # settled, at the earliest, from the next sample on
    ma[A_SETTLE] = (k + 1) * T if has_lam & (abs(lam - lam_true) > LAMBDA_SETTLE_TOL) \
        else settle
    ma[A_NSAMPLES] += 1.0


@njit(cache=True, inline="always")
def internal_at(row, li):
    """row[li], NaN when li < 0: a select over every slot, not a load at a computed index
    (which would keep the lockstep batch's lane loop from vectorising)."""
    v = np.nan
    for m in range(len(row)):
        r = row[m]
        v = r if m == li else v
    return v


@njit(cache=True, inline=INLINE_IN_LANES, **nrt_option(False))
def metrics_tick(ma, mc, k, T, y, u, ua, internals_row):
    """:func:`metrics_sample` in the kernel at t = k·T: θd from the configured trajectory,
    λ̂ from the controller's internals row."""
    t = k * T
    thd, dthd, ddthd = trajectory(mc[M_TRAJ:M_TRAJ + NTRAJ], t)
    lam = internal_at(internals_row, int(mc[M_LAM_INDEX]))
    metrics_sample(ma, mc, k, T, MetricSample(t, thd, y[Y_THT], y[Y_FE], u, ua, lam))


@njit(cache=True)
def metrics_from_trace(ma, mc, T, trace, ev_t, ev_code):
    """The same accumulator from a logged run (``trace``, a
    :class:`~flexarm.sim.records.MetricTrace`): sample by sample, with the events folded in
    as the kernel folds them (those up to t_k before sample k)."""
    t = trace.t
    metrics_reset(ma)
    j = 0
    n_ev = ev_t.shape[0]
    for k in range(t.shape[0]):
        j0 = j
        while j < n_ev and ev_t[j] <= t[k] + 1e-6 * T:
            j += 1
        metrics_events(ma, ev_t, ev_code, j0, j)
        metrics_sample(ma, mc, k, T, MetricSample(t[k], trace.thd[k], trace.tht[k],
                                                  trace.fe[k], trace.u[k], trace.ua[k],
                                                  trace.lam[k]))


METRIC_NAMES = ("e_p_deg", "e_f_N", "rmse", "rmsv_V", "u_max_V", "time_saturated_s",
                "t_contact_s", "n_separations", "force_final_N", "force_error_final_pct",
                "lambda_hat_final", "lambda_settle_s", "free_tracking_error_max_deg",
                "force_error_last_max_N")


def metrics_from_accumulators(MA: np.ndarray, MC: np.ndarray, T: float) -> dict[str, np.ndarray]:
    """The :class:`flexarm.analysis.metrics.PaperMetrics` numbers of a batch's accumulators
    (rows of ``MA`` with their configurations ``MC``; eqs. 54–55: every sum normalised by
    t_f), one array per metric; a single run is :func:`metrics_from_accumulator`."""
    MA = np.asarray(MA, dtype=float)
    MC = np.asarray(MC, dtype=float)
    t_f = MC[:, M_TF]
    e_p = np.sqrt(MA[:, A_POS] * T / t_f)
    e_f = np.sqrt((MA[:, A_FORCE] + MA[:, A_FPEND]) * T / t_f)  # A_FPEND: see the docstring
    f_d = MC[:, M_FD]
    lam_final = MA[:, A_LAMFINAL]
    with np.errstate(invalid="ignore"):
        settled = np.isfinite(lam_final) & (np.abs(lam_final - MC[:, M_LAM]) <= LAMBDA_SETTLE_TOL)
    with np.errstate(divide="ignore", invalid="ignore"):
        force_error = np.where(f_d != 0, 100.0 * (MA[:, A_FFINAL] - f_d) / f_d, np.nan)
    return {
        "e_p_deg": e_p,
        "e_f_N": e_f,
        "rmse": e_p + e_f,
        "rmsv_V": np.sqrt(MA[:, A_U] * T / t_f),
        "u_max_V": MA[:, A_UMAX].copy(),
        "time_saturated_s": MA[:, A_NSAT] * T,
        "t_contact_s": MA[:, A_TCONTACT].copy(),
        "n_separations": MA[:, A_NSEP].astype(np.int64),
        "force_final_N": MA[:, A_FFINAL].copy(),
        "force_error_final_pct": force_error,
        "lambda_hat_final": lam_final.copy(),
        "lambda_settle_s": np.where(settled, MA[:, A_SETTLE], np.nan),
        "free_tracking_error_max_deg": np.where(MA[:, A_NFREE] > 0, MA[:, A_FREEMAX], np.nan),
        "force_error_last_max_N": MA[:, A_FLAST].copy(),
    }


def metrics_from_accumulator(ma: np.ndarray, mc: np.ndarray, T: float) -> dict[str, float]:
    """:func:`metrics_from_accumulators` of one run, as Python numbers."""
    rows = metrics_from_accumulators(np.asarray(ma)[None, :], np.asarray(mc)[None, :], T)
    return {k: v[0].item() for k, v in rows.items()}
