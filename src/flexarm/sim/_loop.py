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
    batch_horizon,
    finish,
)
from ._online_metrics import metrics_reset
from .records import PlantState, RunEnd, RunInputs, RunOutputs, SampleContext

# --- hooks: flexarm.kernel.codegen replaces the lines from here to the end marker ---
from ..plant import _advance as plant
from . import _sample as sample
from ..control.basic import hold_step as controller_step
# --- end of hooks ---

model = plant.model


# nogil: runs alongside other threads (an identification's Jacobian); an entry: Python
# calls it, and so does run_variant (one compile for both)
@njit(cache=True, nogil=True, entry=True)
def closed_loop(run, horizon, out):
    """Run the controller against the plant for ``horizon.n_ticks`` samples.

    ``run`` (:class:`~flexarm.sim.records.RunInputs`): the plant vector, initial state,
    controller vectors, sub-steps, sensors and metrics configuration; ``horizon``
    (:class:`~flexarm.sim.records.Horizon`): the sample time and the limits; ``out``
    (:class:`~flexarm.sim.records.RunOutputs`): what the run writes.

    Logs every ``out.log_every``-th sample k into column k / log_every of ``out.sig``
    (shape (NSIG, n_ticks // log_every + 1), rows :data:`flexarm.sim._kernel.SIGNALS`) and
    of ``out.internals`` (n_internals rows) when ``sig`` has columns (an empty ``sig`` logs
    nothing: batch mode); accumulates the metrics configured by ``run.mc`` into ``out.ma``
    (:mod:`flexarm.sim._online_metrics`). Events go to ev_t/ev_code/ev_x (kept when
    ``out.keep_events``, else only folded into the metrics). ``out.info`` receives status,
    last valid row, event counts and the mode at the end (or at failure); ``out.x_end``
    the final (or offending) state. ``run.sp``/``run.gl_noise``: sensor realism and the
    coupling-torque noise sequence (one value per sample, or empty).
    """
    p = run.p
    cp = run.cp
    cs = run.cs
    internals = out.internals
    n_ticks = horizon.n_ticks
    T = horizon.T
    xa = run.x0.copy()
    mode = np.zeros(2, dtype=np.int64)
    plant.initial_mode(xa, p, mode)
    x = plant.load(xa)
    contact = mode[MODE_CONTACT]
    C = model.consts(p, 0.0)
    state = PlantState(x, contact, mode[MODE_SLIP], C, model.link(x, contact, C))
    n_ev = np.zeros(2, dtype=np.int64)
    ls = np.zeros(NLS)
    n_int = internals.shape[0]
    row = np.zeros(n_int)  # the controller's internals of the current sample
    ctx = SampleContext(p, run.nsub, run.sp, run.gl_noise, np.zeros(NY), np.zeros(NY), ls,
                        out.sig, row, run.mc, out.ma, out.ev_t, out.ev_code, out.ev_x, n_ev)
    logging = out.sig.shape[1] > 0
    log_every = out.log_every
    ls[LS_LOG_EVERY] = log_every if logging else 0
    status = STATUS_COMPLETED
    last = n_ticks
    metrics_reset(out.ma)
    for k in range(n_ticks + 1):
        sample.sample_measure(k, state, ctx, T)
        if logging:
            for j in range(n_int):
                row[j] = 0.0
        u_new = controller_step(k, k * T, ctx.ym, cp, cs, row)
        if logging and k % log_every == 0:
            for j in range(n_int):
                internals[j, k // log_every] = row[j]
        code, rc, u, ua, state = sample.sample_hold(k, u_new, state, horizon, ctx)
        if code == TICK_DIVERGED:
            status = STATUS_DIVERGED
            last = k - 1
            break
        if code == TICK_LAST:
            break
        if not out.keep_events:
            n_ev[0] = 0
        if rc:
            status = STATUS_FAILED
            last = k
            break
    finish(out.info, out.x_end, RunEnd(status, last, state.contact, state.slip), n_ticks, n_ev,
           state.x)


@njit(cache=True, nogil=True)
def run_variant(i, batch, out):
    """Variant i of ``batch`` (:class:`~flexarm.sim.records.BatchArrays`): the single-run
    kernel without traces (its own scratch arrays), its rows of ``out``
    (:class:`~flexarm.sim.records.BatchOutputs`) written."""
    max_ev = batch.max_ev
    # the kernel empties the event buffer every sample and fails a sample with more than
    # max_ev events, so max_ev + 2 slots (with a break-away at the sample) never overflow
    ev_t = np.zeros(max_ev + 2)
    ev_code = np.zeros(max_ev + 2, dtype=np.int64)
    run = RunInputs(batch.P[i], batch.X0[i], batch.CP[i], batch.CS0[i].copy(), batch.NSUB[i],
                    batch.SP[i], batch.NOISE[i], batch.MC[i])
    # np.bool_ / np.int64, not the literals False and 1: numba would compile closed_loop a
    # second time, specialised on Literal[bool](False) and Literal[int](1), for the batch
    log = RunOutputs(np.zeros((NSIG, 0)), np.zeros((batch.n_int, 0)), np.int64(1), ev_t,
                     ev_code, np.zeros(0), np.bool_(False), out.MA[i], out.INFO[i],
                     out.XEND[i])
    closed_loop(run, batch_horizon(batch), log)


# nogil: a study prepares its next chunk meanwhile
@njit(cache=True, parallel=True, nogil=True, entry=True)
def closed_loop_batch(batch, out):
    """Run variant i = 0..n−1 of ``batch`` (:class:`~flexarm.sim.records.BatchArrays`)
    into row i of ``out`` (:class:`~flexarm.sim.records.BatchOutputs`).

    Variants are spread over numba's threads (``prange``); each writes only its own rows
    of the outputs, so the result does not depend on the thread count.
    """
    for i in prange(batch.P.shape[0]):
        run_variant(np.int64(i), batch, out)


@njit(cache=True, nogil=True, entry=True)
def closed_loop_batch_serial(batch, out):
    """:func:`closed_loop_batch` on the calling thread only, without the GIL (for callers
    that parallelise themselves): the very same per-variant code, bit for bit."""
    for i in range(batch.P.shape[0]):
        run_variant(i, batch, out)
