"""One sample of the closed loop over a link model's advance: the code every stepping loop
runs around its controller.

A sample k has two halves with the controller between them:

:func:`sample_measure`
    the plant's true signals y at t_k and what the sensors give of them, ym (encoder
    quantisation, differenced rate, Γ_l offset and noise: :func:`flexarm.sim._kernel.sense`).
:func:`sample_hold`
    the controller's voltage u_k held over [t_k, t_{k+1}): delay, saturation, the divergence
    test, the log and the metrics (:func:`flexarm.sim._kernel.tick_apply`), a stuck motor's
    break-away at the sample, the located-event advance over the interval and its events
    into the metrics.

The compiled closed loop (:func:`flexarm.sim._loop.closed_loop`) and the environments'
step (:mod:`flexarm.envs._step`) are both thin drivers over these two functions, so an
environment driven by a controller's voltages gives the run :func:`flexarm.simulate`
gives, bit for bit.

Written once for every link model. This module, as it stands, is the instance for the
lumped model; :mod:`flexarm.sim._codegen` (:func:`~flexarm.sim._codegen.sample_module`)
writes the instance for any other model by replacing the block of hook imports below.
"""

from __future__ import annotations

import numpy as np
from numba import types

from .._jit import njit
from .._numba_internals import nrt_option
from ..kernel.lanes import float_count, returned_type
from ..plant.layout import EV_BREAKAWAY, Y_THM
from ._kernel import LS_THM_PREV, TICK_CONTINUE, sense, tick_apply
from ._online_metrics import metrics_events
from .records import PlantState

# --- hooks: flexarm.kernel.codegen replaces the lines from here to the end marker ---
from ..plant import _advance as plant
# --- end of hooks ---

model = plant.model


def _plain_floats() -> bool:
    """Whether a sample of this model handles only floats besides the arrays it is passed:
    its interval constants, its state and its link outputs are tuples of float64 (the
    lumped model's; the beam's constants carry arrays)."""
    C = returned_type(model.consts, (types.float64[::1], types.float64))
    X = returned_type(plant.load, (types.float64[::1],))
    if C is None or X is None:  # a model whose hooks need more context: count references
        return False
    aux = returned_type(model.link, (X, types.int64, C))
    return all(t is not None and float_count(t) is not None for t in (C, X, aux))


#: The two halves are compiled functions of their own, shared by every controller's loop
#: (and the environments) of this model, and compiled once for all of them. Then, for a
#: model of plain floats, without reference counting: a call would otherwise count
#: references on each of the arrays it is passed, a sixth of a paper-08 run (measured:
#: 19.8 against 17.0 ms of CPU; 16.8 ms without the counting), which is why they were
#: inlined into each loop before (numba typing them again for every controller).
NRT_FREE = _plain_floats()


@njit(cache=True, **nrt_option(not NRT_FREE))
def sample_measure(k, state, ctx, T):
    """Sample k, first half: the true signals of the plant's ``state`` (a
    :class:`~flexarm.sim.records.PlantState`) into ``ctx.y``, the measured ones into
    ``ctx.ym``; the measured θm kept in the loop state for the next difference (``ctx`` the
    run's :class:`~flexarm.sim.records.SampleContext`, ``T`` the sample time)."""
    y = ctx.y
    ym = ctx.ym
    ls = ctx.ls
    model.measure(state.x, state.contact, state.slip, state.C, state.aux, y)
    sense(y, ym, ctx.sp, ctx.gl_noise, k, ls[LS_THM_PREV], T)
    ls[LS_THM_PREV] = ym[Y_THM]


@njit(cache=True, **nrt_option(not NRT_FREE))
def sample_hold(k, u_new, state, horizon, ctx):
    """Sample k, second half: the controller's ``u_new`` through
    :func:`~flexarm.sim._kernel.tick_apply` (``ctx.y`` the true signals of sample k), then
    — unless that says the run ends here — the break-away test with the new input and the
    advance of ``state`` (a :class:`~flexarm.sim.records.PlantState`) over [k·T, (k + 1)·T]
    with ``ctx.nsub`` RK4 sub-steps, its events appended to ctx.ev_t/ev_code/ev_x at
    ctx.n_ev[0] and folded into the metrics ``ctx.ma``.

    Returns (code, rc, u, ua, state): the tick's code (TICK_CONTINUE, TICK_DIVERGED or
    TICK_LAST: then the state comes back unchanged), the advance's rc (1: more than
    ``horizon.max_ev`` events in the interval), the command and the applied voltage, and
    the plant at t_{k+1}: its state, mode, interval constants and link outputs.
    """
    x = state.x
    code, u, ua = tick_apply(k, u_new, x, ctx.y, horizon, ctx)
    if code != TICK_CONTINUE:
        return code, 0, u, ua, state
    contact = state.contact
    slip = state.slip
    p = ctx.p
    ev_t = ctx.ev_t
    ev_code = ctx.ev_code
    ev_x = ctx.ev_x
    n_ev = ctx.n_ev
    T = horizon.T
    n0 = n_ev[0]
    C = model.consts(p, ua)
    new_slip = model.input_jump(x, contact, slip, C, state.aux)
    if new_slip != slip:
        slip = new_slip
        plant.record_event(k * T, np.int64(EV_BREAKAWAY), x, ev_t, ev_code, ev_x, n_ev)
    x, contact, slip, aux, rc = plant.advance_c(x, contact, slip, C, k * T, T, ctx.nsub, ev_t,
                                                ev_code, ev_x, n_ev, horizon.max_ev)
    metrics_events(ctx.ma, ev_t, ev_code, n0, n_ev[0])
    return code, rc, u, ua, PlantState(x, contact, slip, C, aux)
