"""The compiled closed loop and its batches, over a plant's advance and a controller's step.

Written once, a thin driver over one sample's code (:mod:`flexarm.sim._sample`, shared with
the environments). This module, as it stands, is the instance for the lumped model with the
hold controller; :mod:`flexarm.sim._codegen` writes the instance for any (link model,
compiled controller) pair by replacing the block of hook imports below, so the kernel is
specialised at compile time — the controller's step and the model's hooks inlined, no
registry of kinds — and numba caches each instance like any module.

Sample-and-hold convention (tested): at tick t_k = k·T (k an integer, never accumulated)
the controller sees the plant at t_k (after everything that happened on [t_{k−1}, t_k]),
produces u_k, and u_k is held on [t_k, t_{k+1}). Column k of the log holds x(t_k) with u_k.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit, prange
from ..plant.layout import MODE_CONTACT, MODE_SLIP, NY
from ._kernel import (
    LS_LOG_EVERY,
    NLS,
    NSIG,
    STATUS_COMPLETED,
    STATUS_DIVERGED,
    STATUS_FAILED,
    TICK_DIVERGED,
    TICK_LAST,
    finish,
)
from ._online_metrics import metrics_reset

# --- hooks: flexarm.kernel.codegen replaces the lines from here to the end marker ---
from ..plant import _advance as plant
from . import _sample as sample
from ..control.basic import hold_step as controller_step
# --- end of hooks ---

model = plant.model


# nogil: runs alongside other threads (an identification's Jacobian); an entry: Python
# calls it, and so does run_variant (one compile for both)
@njit(cache=True, nogil=True, entry=True)
def closed_loop(p, x0, cp, cs, T, n_ticks, nsub, div_angle, max_ev, sp, gl_noise, mc, ma, sig,
                internals, ev_t, ev_code, ev_x, keep_events, info, x_end, log_every):
    """Run the controller against the plant for n_ticks samples.

    Logs every ``log_every``-th sample k into column k / log_every of ``sig`` (shape
    (NSIG, n_ticks // log_every + 1), rows :data:`flexarm.sim._kernel.SIGNALS`) and of
    ``internals`` (n_internals rows) when ``sig`` has columns (an empty ``sig`` logs
    nothing: batch mode); accumulates the
    metrics configured by ``mc`` into ``ma`` (:mod:`flexarm.sim._online_metrics`). Events go
    to ev_t/ev_code/ev_x (kept when ``keep_events``, else only folded into the metrics).
    ``info`` receives status, last valid row, event counts and the mode at the end (or at
    failure); ``x_end`` the final (or offending) state. ``sp``/``gl_noise``: sensor
    realism and the coupling-torque noise sequence (one value per sample, or empty).
    """
    xa = x0.copy()
    mode = np.zeros(2, dtype=np.int64)
    plant.initial_mode(xa, p, mode)
    x = plant.load(xa)
    contact = mode[MODE_CONTACT]
    slip = mode[MODE_SLIP]
    C = model.consts(p, 0.0)
    aux = model.link(x, contact, C)
    y = np.zeros(NY)
    ym = np.zeros(NY)
    n_ev = np.zeros(2, dtype=np.int64)
    ls = np.zeros(NLS)
    n_int = internals.shape[0]
    row = np.zeros(n_int)  # the controller's internals of the current sample
    logging = sig.shape[1] > 0
    ls[LS_LOG_EVERY] = log_every if logging else 0
    status = STATUS_COMPLETED
    last = n_ticks
    metrics_reset(ma)
    for k in range(n_ticks + 1):
        sample.sample_measure(x, contact, slip, C, aux, y, ym, sp, gl_noise, k, ls, T)
        if logging:
            for j in range(n_int):
                row[j] = 0.0
        u_new = controller_step(k, k * T, ym, cp, cs, row)
        if logging and k % log_every == 0:
            for j in range(n_int):
                internals[j, k // log_every] = row[j]
        code, rc, u, ua, x, contact, slip, C, aux = sample.sample_hold(
            k, n_ticks, T, u_new, x, contact, slip, C, aux, y, p, sp, ls, div_angle, sig, row,
            mc, ma, nsub, ev_t, ev_code, ev_x, n_ev, max_ev)
        if code == TICK_DIVERGED:
            status = STATUS_DIVERGED
            last = k - 1
            break
        if code == TICK_LAST:
            break
        if not keep_events:
            n_ev[0] = 0
        if rc:
            status = STATUS_FAILED
            last = k
            break
    finish(info, x_end, status, last, n_ticks, n_ev, contact, slip, x)


@njit(cache=True, nogil=True)
def run_variant(i, P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC, n_int,
                MA, INFO, XEND):
    """Variant i: the single-run kernel without traces (its own scratch arrays)."""
    sig = np.zeros((NSIG, 0))
    internals = np.zeros((n_int, 0))
    # the kernel empties the event buffer every sample and fails a sample with more than
    # max_ev events, so max_ev + 2 slots (with a break-away at the sample) never overflow
    ev_t = np.zeros(max_ev + 2)
    ev_code = np.zeros(max_ev + 2, dtype=np.int64)
    ev_x = np.zeros(0)
    cs = CS0[i].copy()
    # np.bool_ / np.int64, not the literals False and 1: numba would compile closed_loop a
    # second time, specialised on Literal[bool](False) and Literal[int](1), for the batch
    closed_loop(P[i], X0[i], CP[i], cs, T, n_ticks, NSUB[i], div_angle, max_ev, SP[i],
                NOISE[i], MC[i], MA[i], sig, internals, ev_t, ev_code, ev_x, np.bool_(False),
                INFO[i], XEND[i], np.int64(1))


# nogil: a study prepares its next chunk meanwhile
@njit(cache=True, parallel=True, nogil=True, entry=True)
def closed_loop_batch(P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC,
                      n_int, MA, INFO, XEND):
    """Run variant i = 0..len(P)−1 with plant P[i], controller vectors CP[i], CS0[i].

    Variants are spread over numba's threads (``prange``); each writes only its own rows
    of MA, INFO and XEND, so the result does not depend on the thread count.
    """
    for i in prange(P.shape[0]):
        run_variant(np.int64(i), P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC,
                    n_int, MA, INFO, XEND)


@njit(cache=True, nogil=True, entry=True)
def closed_loop_batch_serial(P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE,
                             MC, n_int, MA, INFO, XEND):
    """:func:`closed_loop_batch` on the calling thread only, without the GIL (for callers
    that parallelise themselves): the very same per-variant code, bit for bit."""
    for i in range(P.shape[0]):
        run_variant(i, P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC,
                    n_int, MA, INFO, XEND)

