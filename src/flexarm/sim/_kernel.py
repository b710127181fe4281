"""The per-sample pieces of the closed loop that do not depend on the plant or controller.

Sensing, saturation, the divergence test, logging and the status codes; the loop itself
is :mod:`flexarm.sim._loop` (one instance per link model and controller).

The logs are signal-major — ``sig[i, k]`` is signal i (:data:`SIGNALS`) at sample k,
``internals[j, k]`` internal j — so that each signal of a result is a contiguous row
of the kernel's own array, without a transposed copy.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from .._scalar import clip, max2
from .._numba_internals import nrt_option
from ..plant.layout import (
    P_USAT,
    Y_CONTACT,
    Y_DTHM,
    Y_DTHT,
    Y_GL,
    Y_SLIP,
    Y_THC,
    Y_THM,
    Y_THT,
)
from ._online_metrics import metrics_tick
from .records import Horizon
from .status import COMPLETED_CODE, DIVERGED_CODE, FAILED_CODE

#: Logged signals: (name, unit, long name). Row i of the signal log.
SIGNALS = (
    ("time", "s", "time"),
    ("motor_angle", "rad", "motor angle θm (gear output)"),
    ("motor_rate", "rad/s", "motor rate θ̇m"),
    ("tip_angle", "rad", "tip angle θt"),
    ("tip_rate", "rad/s", "tip rate θ̇t"),
    ("contact_angle", "rad", "angle θc of the point λl"),
    ("contact_rate", "rad/s", "rate θ̇c of the point λl"),
    ("contact_force", "N", "contact force F_e on the environment"),
    ("coupling_torque", "N m", "coupling torque Γ_l at the link root"),
    ("command_voltage", "V", "commanded voltage u"),
    ("applied_voltage", "V", "applied (saturated) voltage"),
    ("contact", "1", "in contact (1) or free (0)"),
    ("slip", "1", "motor slipping forwards (1), backwards (-1) or stuck (0)"),
)
NSIG = len(SIGNALS)
(S_T, S_THM, S_DTHM, S_THT, S_DTHT, S_THC, S_DTHC, S_FE, S_GL, S_U, S_UA, S_CONTACT,
 S_SLIP) = range(NSIG)
# rows 1..8 are y[0..7] in order (log_row copies them in a loop)
assert (S_GL - S_THM, Y_GL - Y_THM, S_THM - Y_THM) == (Y_CONTACT - 1, Y_CONTACT - 1, 1)

#: the kernel's status codes (:class:`flexarm.sim.status.Status`)
STATUS_COMPLETED, STATUS_DIVERGED, STATUS_FAILED = COMPLETED_CODE, DIVERGED_CODE, FAILED_CODE

# info vector returned by the kernel
I_STATUS, I_LAST, I_NEV, I_EV_LOST, I_CONTACT, I_SLIP, I_TICK = range(7)
NINFO = 7


@njit(cache=True, inline="always")
def finish(info, x_end, end, n_ticks, n_ev, x):
    """The end of a run (``end``, a :class:`~flexarm.sim.records.RunEnd`: status, last
    valid sample, the mode) into ``info`` with the event counts ``n_ev``, and its final (or
    offending) state into ``x_end`` (x: tuple or array)."""
    info[I_STATUS] = end.status
    info[I_LAST] = end.last
    info[I_NEV] = n_ev[0]
    info[I_EV_LOST] = n_ev[1]
    info[I_CONTACT] = end.contact
    info[I_SLIP] = end.slip
    info[I_TICK] = end.last + 1 if end.status != STATUS_COMPLETED else n_ticks
    for m in range(len(x)):
        x_end[m] = x[m]


@njit(cache=True, inline="always")
def batch_horizon(batch):
    """The :class:`~flexarm.sim.records.Horizon` of a
    :class:`~flexarm.sim.records.BatchArrays`."""
    return Horizon(batch.T, batch.n_ticks, batch.div_angle, batch.max_ev)


@njit(cache=True, inline="always")
def log_row(sig, k, t, y, u, ua):
    """Sample k into column k of the signal-major log ``sig``: time, the measured signals
    θm … Γ_l (rows 1–8, in y's order), u, applied u, contact, slip."""
    sig[S_T, k] = t
    for i in range(Y_CONTACT):
        sig[S_THM + i, k] = y[i]
    sig[S_U, k] = u
    sig[S_UA, k] = ua
    sig[S_CONTACT, k] = y[Y_CONTACT]
    sig[S_SLIP, k] = y[Y_SLIP]


@njit(cache=True, inline="always")
def is_diverged(x, y, u, div_angle, T):
    """Non-finite state or input, or angles/rates (in y) beyond the declared bounds."""
    if not np.isfinite(u):
        return True
    for i in range(len(x)):
        if not np.isfinite(x[i]):
            return True
    for i in (Y_THM, Y_THT, Y_THC):
        if abs(y[i]) > div_angle:
            return True
    for i in (Y_DTHM, Y_DTHT):
        if abs(y[i]) * T > div_angle:
            return True
    return False


# ---- sensing and actuation realism (vector ``sp``); all off by default
SP_ENCODER = 0  # encoder resolution of θm [rad] (0: exact)
SP_DIFF_VELOCITY = 1  # 1: θ̇m estimated by differencing the (quantised) angle
SP_GL_OFFSET = 2  # offset on the coupling-torque measurement [N m]
SP_DELAY = 3  # 1: one-sample computation delay (u_k applied on [t_{k+1}, t_{k+2}))
NSP = 4


@njit(cache=True, inline="always")
def sense(y, ym, sp, gl_noise, k, thm_prev, T):
    """Measured signals from true ones: ym = y with θm, θ̇m, Γ_l corrupted as configured."""
    for i in range(y.shape[0]):
        ym[i] = y[i]
    res = sp[SP_ENCODER]
    if res > 0.0:
        ym[Y_THM] = res * np.floor(y[Y_THM] / res + 0.5)
    if sp[SP_DIFF_VELOCITY] != 0.0:
        ym[Y_DTHM] = (ym[Y_THM] - thm_prev) / T if k > 0 else 0.0
    noise = gl_noise[k] if gl_noise.shape[0] > k else 0.0
    ym[Y_GL] = y[Y_GL] + sp[SP_GL_OFFSET] + noise


# loop state vector ``ls``: what the sampling loop itself remembers between samples, and
# the stride of its log (LS_LOG_EVERY: sample k goes to column k / stride when the stride
# divides k; 0 in a loop that keeps no log, e.g. the batches)
LS_THM_PREV, LS_U_PREV, LS_LOG_EVERY = range(3)
NLS = 3
TICK_CONTINUE, TICK_DIVERGED, TICK_LAST = 0, 1, 2


@njit(cache=True, inline="always")
def tick_saturate(k, u_new, x, y, p, sp, ls, horizon):
    """Sample k, second half, up to the log: delay, saturation, divergence check (``horizon``
    a :class:`~flexarm.sim.records.Horizon`; ``p``, ``sp``, ``ls`` the plant, sensor and
    loop-state vectors).

    Returns (code, u, ua): TICK_DIVERGED, TICK_LAST or TICK_CONTINUE."""
    delay = sp[SP_DELAY] != 0.0  # (loads and stores unconditional: lane loops vectorise)
    u_prev = ls[LS_U_PREV]
    u = u_prev if delay else u_new
    ls[LS_U_PREV] = u_new if delay else u_prev
    usat = p[P_USAT]
    ua = clip(u, -usat, usat)
    if is_diverged(x, y, u_new, horizon.div_angle, horizon.T):
        return TICK_DIVERGED, u, ua
    return (TICK_LAST if k == horizon.n_ticks else TICK_CONTINUE), u, ua


@njit(cache=True, **nrt_option(False))  # allocates nothing: counts no references
def tick_apply(k, u_new, x, y, horizon, ctx):
    """Sample k, second half: :func:`tick_saturate`, then the log (every
    ``ls[LS_LOG_EVERY]``-th sample, when ``ctx.sig`` has columns) and the metrics (every
    sample) unless it diverged (nothing logged then). ``ctx``: the run's
    :class:`~flexarm.sim.records.SampleContext` (``y`` its true signals of sample k).

    Returns (code, u, ua): TICK_DIVERGED, TICK_LAST or TICK_CONTINUE.
    """
    ls = ctx.ls
    code, u, ua = tick_saturate(k, u_new, x, y, ctx.p, ctx.sp, ls, horizon)
    if code == TICK_DIVERGED:
        return code, u, ua
    sig = ctx.sig
    if sig.shape[1] > 0:
        every = max2(1, int(ls[LS_LOG_EVERY]))  # sim.log_every: every k-th sample logged
        if k % every == 0:
            log_row(sig, k // every, k * horizon.T, y, u, ua)
    metrics_tick(ctx.ma, ctx.mc, k, horizon.T, y, u, ua, ctx.row)
    return code, u, ua
