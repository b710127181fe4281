"""The compiled closed-loop kernel.

Sample-and-hold convention (written once, here, and tested): at tick
t_k = k·T (k an integer, never accumulated) the controller sees the plant at
t_k (after everything that happened on [t_{k−1}, t_k]), produces u_k, and
u_k is held on [t_k, t_{k+1}). Column k of the log holds x(t_k) with u_k.

The logs are signal-major — ``sig[i, k]`` is signal i (:data:`SIGNALS`) at sample k,
``internals[j, k]`` internal j — so that each signal of a result is a contiguous row
of the kernel's own array, without a transposed copy.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..control.compiled import controller_step
from ..plant.layout import (
    EV_BREAKAWAY,
    MODE_CONTACT,
    MODE_SLIP,
    NEV,
    NY,
    P_KIND,
    P_USAT,
    PLANT_LUMPED,
    X_DTHM,
    X_DTHT,
    X_THC,
    X_THM,
    X_THT,
    Y_CONTACT,
    Y_DTHC,
    Y_DTHM,
    Y_DTHT,
    Y_FE,
    Y_GL,
    Y_SLIP,
    Y_THC,
    Y_THM,
    Y_THT,
)
from ..plant.model import initial_mode, outputs, update_mode_for_input
from .integrate import G_LINK, W_ROWS, advance, record_event
from .online_metrics import metrics_events, metrics_reset, metrics_sample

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

STATUS_COMPLETED = 0
STATUS_DIVERGED = 1
STATUS_FAILED = 2

# info vector returned by the kernel
I_STATUS, I_LAST, I_NEV, I_EV_LOST, I_CONTACT, I_SLIP, I_TICK = range(7)
NINFO = 7

#: how far past zero an event may be seen unbracketed before it is applied late:
#: gap [rad], force [N], motor rate [rad/s], torque [N·m]
EVENT_TOL = np.array([1e-10, 1e-9, 1e-10, 1e-9])


@njit(cache=True, inline="always")
def measure(x, mode, p, y):
    """True plant signals at a sample instant, into the measurement vector y."""
    outputs(x, mode, p, y)


@njit(cache=True, inline="always")
def log_row(sig, k, t, y, u, ua):
    """Sample k into column k of the signal-major log ``sig``."""
    sig[S_T, k] = t
    sig[S_THM, k] = y[Y_THM]
    sig[S_DTHM, k] = y[Y_DTHM]
    sig[S_THT, k] = y[Y_THT]
    sig[S_DTHT, k] = y[Y_DTHT]
    sig[S_THC, k] = y[Y_THC]
    sig[S_DTHC, k] = y[Y_DTHC]
    sig[S_FE, k] = y[Y_FE]
    sig[S_GL, k] = y[Y_GL]
    sig[S_U, k] = u
    sig[S_UA, k] = ua
    sig[S_CONTACT, k] = y[Y_CONTACT]
    sig[S_SLIP, k] = y[Y_SLIP]


@njit(cache=True, inline="always")
def is_diverged(x, y, u, div_angle, T):
    """Non-finite state or input, or angles/rates (in y) beyond the declared bounds."""
    if not np.isfinite(u):
        return True
    for i in range(x.shape[0]):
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


# loop state vector ``ls``: what the sampling loop itself remembers between samples
LS_THM_PREV, LS_U_PREV = range(2)
NLS = 2
TICK_CONTINUE, TICK_DIVERGED, TICK_LAST = 0, 1, 2


@njit(cache=True, inline="always")
def tick_observe(k, x, mode, p, y, ym, sp, gl_noise, ls, T):
    """Sample k, first half: true signals y and what the controller measures, ym."""
    measure(x, mode, p, y)
    sense(y, ym, sp, gl_noise, k, ls[LS_THM_PREV], T)
    ls[LS_THM_PREV] = ym[Y_THM]


@njit(cache=True, inline="always")
def tick_observe_lumped(k, x, mode, link, y, ym, sp, gl_noise, ls, T):
    """:func:`tick_observe` of the lumped plant after an :func:`advance`, which left the
    link outputs (θ̇c, F_e, Γ_l) of this very state and mode in ``link`` (the numbers
    :func:`measure` would compute)."""
    y[Y_THM] = x[X_THM]
    y[Y_DTHM] = x[X_DTHM]
    y[Y_THT] = x[X_THT]
    y[Y_DTHT] = x[X_DTHT]
    y[Y_THC] = x[X_THC]
    y[Y_DTHC] = link[0]
    y[Y_FE] = link[1]
    y[Y_GL] = link[2]
    y[Y_CONTACT] = mode[MODE_CONTACT]
    y[Y_SLIP] = mode[MODE_SLIP]
    sense(y, ym, sp, gl_noise, k, ls[LS_THM_PREV], T)
    ls[LS_THM_PREV] = ym[Y_THM]


@njit(cache=True, inline="always")
def tick_apply(k, n_ticks, T, u_new, x, y, p, sp, ls, div_angle, sig, row, mc, ma):
    """Sample k, second half: delay, saturation, divergence check, log, metrics.

    Returns (code, u, ua): TICK_DIVERGED (nothing logged), TICK_LAST or TICK_CONTINUE.
    """
    t = k * T
    if sp[SP_DELAY] != 0.0:
        u = ls[LS_U_PREV]
        ls[LS_U_PREV] = u_new
    else:
        u = u_new
    usat = p[P_USAT]
    ua = min(max(u, -usat), usat)
    if is_diverged(x, y, u_new, div_angle, T):
        return TICK_DIVERGED, u, ua
    if sig.shape[1] > 0:
        log_row(sig, k, t, y, u, ua)
    metrics_sample(ma, mc, k, t, T, y, u, ua, row, k == n_ticks)
    return (TICK_LAST if k == n_ticks else TICK_CONTINUE), u, ua


@njit(cache=True)
def closed_loop(p, x0, kind, cp, cs, T, n_ticks, nsub, div_angle, max_ev, sp, gl_noise,
                mc, ma, sig, internals, ev_t, ev_code, keep_events, info, x_end):
    """Run a compiled controller against the plant for n_ticks samples.

    Logs columns 0..n_ticks of ``sig`` (shape (NSIG, n_ticks + 1), rows :data:`SIGNALS`)
    and ``internals`` (shape (n_internals, n_ticks + 1)) when ``sig`` has columns (an
    empty ``sig`` logs nothing: batch mode); accumulates the
    metrics configured by ``mc`` into ``ma`` (:mod:`flexarm.sim.online_metrics`).
    Events go to ev_t/ev_code (kept when ``keep_events``, else only folded into the
    metrics). ``info`` receives status, last valid row, event counts and the mode
    at the end (or at failure); ``x_end`` the final (or offending) state.
    ``sp``/``gl_noise``: sensor realism (:data:`NSP`) and the coupling-torque noise
    sequence (one value per sample, or empty).
    """
    x = x0.copy()
    mode = np.zeros(2, dtype=np.int64)
    initial_mode(x, p, mode)
    y = np.zeros(NY)
    ym = np.zeros(NY)
    w = np.zeros((W_ROWS, x.shape[0]))
    g = np.zeros((3, NEV))
    n_ev = np.zeros(2, dtype=np.int64)
    ls = np.zeros(NLS)
    n_int = internals.shape[0]
    row = np.zeros(n_int)  # the controller's internals of the current sample
    logging = sig.shape[1] > 0
    status = STATUS_COMPLETED
    last = n_ticks
    metrics_reset(ma)
    lumped = p[P_KIND] == PLANT_LUMPED
    for k in range(n_ticks + 1):
        if lumped and k > 0:  # advance left the link outputs of x in g[G_LINK]
            tick_observe_lumped(k, x, mode, g[G_LINK], y, ym, sp, gl_noise, ls, T)
        else:
            tick_observe(k, x, mode, p, y, ym, sp, gl_noise, ls, T)
        if logging:
            for j in range(n_int):
                row[j] = 0.0
        u_new = controller_step(kind, k, k * T, ym, cp, cs, row)
        if logging:
            for j in range(n_int):
                internals[j, k] = row[j]
        code, u, ua = tick_apply(k, n_ticks, T, u_new, x, y, p, sp, ls, div_angle, sig, row,
                                 mc, ma)
        if code == TICK_DIVERGED:
            status = STATUS_DIVERGED
            last = k - 1
            break
        if code == TICK_LAST:
            break
        n0 = n_ev[0]
        if update_mode_for_input(x, mode, ua, p):
            record_event(k * T, EV_BREAKAWAY, ev_t, ev_code, n_ev)
        rc = advance(x, mode, ua, p, k * T, T, nsub, EVENT_TOL, w, g, ev_t, ev_code, n_ev,
                     max_ev)
        metrics_events(ma, ev_t, ev_code, n0, n_ev[0])
        if not keep_events:
            n_ev[0] = 0
        if rc:
            status = STATUS_FAILED
            last = k
            break
    info[I_STATUS] = status
    info[I_LAST] = last
    info[I_NEV] = n_ev[0]
    info[I_EV_LOST] = n_ev[1]
    info[I_CONTACT] = mode[MODE_CONTACT]
    info[I_SLIP] = mode[MODE_SLIP]
    info[I_TICK] = last + 1 if status != STATUS_COMPLETED else n_ticks
    for i in range(x.shape[0]):
        x_end[i] = x[i]
