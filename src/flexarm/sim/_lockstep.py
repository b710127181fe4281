"""The lockstep batch kernel: variants in blocks of W lanes, the plant's sub-steps vectorised.

Written once, as :mod:`flexarm.sim._loop` is: this module, as it stands, is the instance for
the lumped model with the hold controller, and :mod:`flexarm.sim._codegen`
(:func:`~flexarm.sim._codegen.lockstep_module`) writes the instance for any (link model,
compiled controller) pair by replacing the block of hook imports below.

It computes what :func:`flexarm.sim._loop.closed_loop_batch` (the per-variant reference
kernel) computes, bit for bit, in another order:

* A block of W variants keeps its plant states and interval constants as structure of
  arrays (slot i of lane l at ``B[(r0 + i)·W + l]``, :mod:`flexarm.kernel.lanes`), and every
  other per-variant vector the sample touches — measurement, loop state, sensor, metric
  configuration and accumulators, plant vector, the controller's parameters, state and
  internals — the same way in the loop buffer Z, whose row offsets are compile-time
  constants (:data:`SIZES`, an instance per vector lengths). B, Z and the controller's
  inner buffer FB are flat views of one allocation. A lane sees each vector as a
  :class:`~flexarm.kernel.lanerow.LaneRow`, so the controller, the sensor and the metrics
  run on it unchanged.
* Each sample: the measurement, the sensor and the controller up to its inner model run
  lane by lane; the inner model (APIDSMC's fictitious arm) advances for all lanes
  together as the plant does (below); then the rest of the sample — the controller after
  its inner model, hold, saturation, divergence test, metrics, input jump, the interval
  constants at the held input — is one branch-free loop over the lanes
  (:func:`sample_end_lanes`, vectorised by LLVM). The lanes that end at the sample are
  finished in a scalar pass after it.
* The plant then advances all lanes together, one RK4 sub-step at a time: one loop over
  the lanes (:func:`substep_lanes`, no branch that LLVM cannot turn into a select, so it
  vectorises) takes the sub-step with the model's own hooks and tests the model's event
  functions at both ends with the reference's firing rule. A lane whose event fires is
  not updated there: it redoes that sub-step alone through the scalar located-event path
  — :func:`flexarm.plant._advance.advance_c` over exactly that sub-step [t_k + j·h, t_k +
  (j+1)·h] (one sub-step of length h: the very expressions of the reference's sub-step
  j) — and rejoins the block.
* Lanes whose variant has fewer sub-steps than the block's largest are masked in the
  sub-steps past their own (padding: their lane-work is spent and thrown away); lanes that
  finished, diverged or failed are masked to the end of the block.

Each sub-step of a lane starts from its state alone (the first RK4 stage and the event
functions at the start are recomputed from it, as the reference's carried values are
these same functions of the same state), so the order of lanes and blocks changes no
number.
"""

from __future__ import annotations

import numpy as np
from numba import types

from .._jit import njit, prange
from .._scalar import max2, min2
from .._numba_internals import nrt_option
from ..plant.layout import EV_BREAKAWAY, NP, NY, Y_THM
from ._kernel import (
    LS_THM_PREV,
    NLS,
    NSP,
    STATUS_COMPLETED,
    STATUS_DIVERGED,
    STATUS_FAILED,
    TICK_CONTINUE,
    TICK_DIVERGED,
    TICK_LAST,
    batch_horizon,
    finish,
    sense,
    tick_saturate,
)
from ..kernel.lanerow import flat_view, lane_row
from ..kernel.lanes import (
    float_count,
    float_slots,
    lane_get,
    lane_put,
    lane_select,
    returned_type,
)
from ._online_metrics import NMA, NMC, metrics_events, metrics_reset, metrics_tick
from .records import BlockScratch, LanePrototypes, RunEnd

# --- hooks: flexarm.kernel.codegen replaces the lines from here to the end marker ---
from ..plant import _advance as plant
from ..control.basic import hold_step as controller_step

#: lengths of the variants' plant vector, controller parameter and state vectors and
#: internals row: compile-time constants of the block's layout (Z below)
SIZES = (NP, 1, 1, 1)
# --- end of hooks ---

from ..control.base import lane_form  # noqa: E402  (after the hooks block)

model = plant.model
NX = plant.NX
LANES = plant.LANES
R_X, R_CONTACT, R_SLIP, R_RUN = plant.R_X, plant.R_CONTACT, plant.R_SLIP, plant.R_RUN
R_NS, R_H, R_FLAG, R_UA, R_C = plant.R_NS, plant.R_H, plant.R_FLAG, plant.R_UA, plant.R_C

#: the controller step's lane form (:class:`flexarm.control.base.LaneForm`), or None: a
#: step without one runs whole, lane by lane (its inner advance, if any, inside it)
LANE_FORM = lane_form(controller_step)

if LANE_FORM is None:
    inner = plant

    @njit(cache=True, inline="always")
    def inner_prototypes(CP, CS0, b0):
        """(state, constants, buffer) of the controller's inner model: none."""
        return 0.0, 0.0, np.zeros(0)

    @njit(cache=True, inline="always")
    def control_begin(l, k, t, y, FB, Z, protos):
        """The controller's part of lane l before the inner model's lockstep advance:
        here its whole step (its voltage into row Z_U); returns the inner sub-steps (0)."""
        cp, cs, out = _controller_rows(Z, l)
        Z[Z_U * LANES + l] = controller_step(k, t, y, cp, cs, out)
        return 0

    @njit(cache=True, inline="always")
    def inner_lockstep(jmax, w, FB, Z, block, protos):
        """The controller's inner model, advanced for all lanes together: nothing here."""
        return

    @njit(cache=True, inline="always")
    def control_end(l, k, t, y, FB, Z, protos):
        """The controller's part of lane l after the inner advance: its voltage."""
        return Z[Z_U * LANES + l]
else:
    inner = LANE_FORM.advance
    ctl_begin = LANE_FORM.begin
    ctl_events = LANE_FORM.events
    ctl_end = LANE_FORM.end
    INNER_MAX_EV = LANE_FORM.max_events

    @njit(cache=True, inline="always")
    def inner_prototypes(CP, CS0, b0):
        """(state, constants, buffer) of the controller's inner model: the types of what
        its ``begin`` gives (called on a copy), and a block buffer of its lanes."""
        go, fx, contact, slip, fC, nsub, dt = ctl_begin(0, 0.0, np.zeros(NY), CP[b0],
                                                        CS0[b0].copy())
        return fx, fC, np.zeros((inner.R_C + float_slots(fC)) * inner.LANES)

    @njit(cache=True, inline="always")
    def control_begin(l, k, t, y, FB, Z, protos):
        """The controller's lane form up to its inner model's advance, which it puts in
        lane l of the inner buffer FB; returns the inner sub-steps of the lane (0: none)."""
        S = inner.LANES
        cp, cs, out = _controller_rows(Z, l)
        go, x, contact, slip, C, nsub, dt = ctl_begin(k, t, y, cp, cs)
        lane_put(FB, S, inner.R_X, l, x)
        FB[inner.R_CONTACT * S + l] = contact
        FB[inner.R_SLIP * S + l] = slip
        lane_put(FB, S, inner.R_C, l, C)
        FB[inner.R_NS * S + l] = nsub
        FB[inner.R_H * S + l] = dt / nsub
        FB[inner.R_RUN * S + l] = 1.0 if go else 0.0
        return nsub if go else 0

    @njit(cache=True, inline="always")
    def inner_lockstep(jmax, w, FB, Z, block, protos):
        """The inner model of every lane that runs it, one sub-step at a time for all
        lanes together (:func:`flexarm.plant._advance.substep_lanes` of its advance); a lane
        whose event fires redoes that sub-step alone through the located path and is
        marked failed (run flag −1) past the step's ``max_events`` events in the sample.

        ``no_p`` (no rows: the inner model's constants are its lanes' columns, not rebuilt)
        and ``nev`` (the lane's event counts, copied out of and back into its controller
        state) are arrays of the types the plant's and the single run's calls pass, so
        numba compiles ``substep_lanes`` and ``advance_c`` once for all of them."""
        S = inner.LANES
        fx, fC = protos.fx, protos.fC
        CNTF, none, no_p, nev = block.CNTF, block.evx, block.no_p, block.nev
        for l in range(w):
            CNTF[l] = 0
        for j in range(jmax):
            if inner.substep_lanes(j, w, FB, fC, no_p, np.int64(0), fx) == 0:
                continue
            for l in range(w):
                if FB[inner.R_FLAG * S + l] == 0.0:
                    continue
                n_ev = ctl_events(lane_row(Z, Z_CS, l, NCSV))
                nev[0] = n_ev[0]
                nev[1] = n_ev[1]
                before = nev[0] + nev[1]
                rc = inner.substep_located(FB, l, lane_get(FB, S, inner.R_C, l, fC), 0.0, j,
                                           none, none, none, nev, INNER_MAX_EV - CNTF[l], fx)
                CNTF[l] += int(nev[0] + nev[1] - before)
                n_ev[0] = nev[0]
                n_ev[1] = nev[1]
                if rc:
                    FB[inner.R_RUN * S + l] = -1.0

    @njit(cache=True, inline="always")
    def control_end(l, k, t, y, FB, Z, protos):
        """The controller's lane form from its inner model's advanced state on: the
        voltage."""
        S = inner.LANES
        fx, fC = protos.fx, protos.fC
        cp, cs, out = _controller_rows(Z, l)
        return ctl_end(k, t, y, cp, cs, out, lane_get(FB, S, inner.R_X, l, fx),
                       int(FB[inner.R_CONTACT * S + l]), int(FB[inner.R_SLIP * S + l]),
                       lane_get(FB, S, inner.R_C, l, fC), FB[inner.R_RUN * S + l] < 0.0)


# ---- the block's loop buffer Z (lane stride LANES, rows below): every per-variant vector the
# sample touches besides the plant's (B) and the inner model's (FB) buffers, each lane's
# view of it a LaneRow (flexarm.kernel.lanerow); its row offsets are compile-time constants
# (SIZES), so LLVM proves the lanes of a loop over them independent
NPV, NCPV, NCSV, NINTV = SIZES
Z_Y = 0  # the true plant signals y
Z_YM = Z_Y + NY  # the measured ones
Z_LS = Z_YM + NY  # the loop state
Z_SP = Z_LS + NLS  # the sensor vector (copied at the block's start)
Z_MC = Z_SP + NSP  # the metrics configuration (copied)
Z_MA = Z_MC + NMC  # the metric accumulators (copied out when the lane finishes)
Z_PV = Z_MA + NMA  # the plant vector (copied)
Z_CP = Z_PV + NPV  # the controller's parameter vector (copied)
Z_CS = Z_CP + NCPV  # its state
Z_ROW = Z_CS + NCSV  # its internals of the sample
Z_U = Z_ROW + NINTV  # its voltage (a step without a lane form)
Z_ACT = Z_U + 1  # 1 while the lane is in the loop, else 0
Z_CODE = Z_ACT + 1  # tick code of the sample (TICK_*)
Z_SLIP = Z_CODE + 1  # the slip mode after the input jump
NZ = Z_SLIP + 1
MA_PROTO = (0.0,) * NMA  # the accumulators as a tuple (lane_get's prototype)


@njit(cache=True, inline="always")
def _controller_rows(Z, l):
    """Lane l's controller parameter vector, state and internals row: views of Z."""
    return (lane_row(Z, Z_CP, l, NCPV), lane_row(Z, Z_CS, l, NCSV),
            lane_row(Z, Z_ROW, l, NINTV))


@njit(cache=True)
def run_block(b0, w, batch, out):
    """Variants b0 .. b0 + w − 1 (w ≤ LANES) of ``batch`` in lockstep (their rows of
    ``out`` written)."""
    S = LANES
    P, X0, CP, CS0, NSUB = batch.P, batch.X0, batch.CP, batch.CS0, batch.NSUB
    SP, MC = batch.SP, batch.MC
    T = batch.T
    max_ev = batch.max_ev
    xp = plant.load(X0[b0])  # the state's type (a tuple of NX floats)
    C0 = model.consts(P[b0], 0.0)  # the constants' type
    fx, fC, FB0 = inner_prototypes(CP, CS0, b0)  # the controller's inner model, if any
    BUF = np.zeros(_plant_length(C0) + NZ * S + FB0.shape[0])
    B, Z, _ = block_views(BUF, C0)  # (FB is set by the controller's lane form)
    # as the reference: the event buffer is emptied every sample and a sample fails past
    # max_ev events, so max_ev + 2 slots (with a break-away at the sample) never overflow
    block = BlockScratch(
        BUF,
        np.zeros(w, dtype=np.int64),  # CNT: events located in the current interval
        np.zeros(w, dtype=np.int64),  # CNTF: events of the controller's inner model
        np.zeros(w, dtype=np.int64),  # N0
        np.zeros((w, max_ev + 2)),  # EVT
        np.zeros((w, max_ev + 2), dtype=np.int64),  # EVC
        np.zeros((w, 2), dtype=np.int64),  # NEVA
        np.zeros(0),  # evx
        np.zeros((0, 0)),  # no_p: the inner model's advance, its arguments' types
        np.zeros(2),  # nev
    )
    mode = np.zeros(2, dtype=np.int64)
    for l in range(w):
        i = b0 + l
        xa = X0[i].copy()
        plant.initial_mode(xa, P[i], mode)
        lane_put(B, S, R_X, l, plant.load(xa))
        B[R_CONTACT * S + l] = mode[0]
        B[R_SLIP * S + l] = mode[1]
        B[R_NS * S + l] = NSUB[i]
        B[R_H * S + l] = T / NSUB[i]
        lane_put(B, S, R_C, l, model.consts(P[i], 0.0))
        _copy_in(Z, Z_SP, l, SP[i], NSP)
        _copy_in(Z, Z_MC, l, MC[i], NMC)
        _copy_in(Z, Z_PV, l, P[i], NPV)
        _copy_in(Z, Z_CP, l, CP[i], NCPV)
        _copy_in(Z, Z_CS, l, CS0[i], NCSV)
        metrics_reset(lane_row(Z, Z_MA, l, NMA))
        Z[Z_ACT * S + l] = 1.0
    ticks(b0, w, batch, out, block, LanePrototypes(xp, C0, fx, fC))


@njit(cache=True, inline="always")
def _plant_length(C0):
    """Length of the plant's rows B of a block buffer (state, mode, flags, constants)."""
    return (R_C + float_slots(C0)) * LANES


@njit(cache=True, inline="always")
def block_views(BUF, C0):
    """(B, Z, FB): the plant's, the loop's and the inner model's rows of block buffer BUF,
    flat views at constant offsets (made in the function that uses them, so that LLVM sees
    one object, :mod:`flexarm.kernel.lanerow`)."""
    nb = _plant_length(C0)
    return flat_view(BUF, 0), flat_view(BUF, nb), flat_view(BUF, nb + NZ * LANES)


@njit(cache=True, inline="always")
def _copy_in(Z, r0, l, v, n):
    for m in range(n):
        Z[(r0 + m) * LANES + l] = v[m]


@njit(cache=True, inline="always")
def _finish_lane(Z, l, out, i, end, n_ticks, n_ev, x):
    """The end of lane l's run (variant i; ``end`` a :class:`~flexarm.sim.records.RunEnd`):
    its info, final state and metric accumulators into its rows of ``out``."""
    finish(out.INFO[i], out.XEND[i], end, n_ticks, n_ev, x)
    MA = out.MA
    for m in range(NMA):
        MA[i, m] = Z[(Z_MA + m) * LANES + l]
    Z[Z_ACT * LANES + l] = 0.0


def _sample_end_lanes(k, w, b0, BUF, P, horizon, protos):
    """The second half of sample k for lanes 0 .. w − 1 in one branch-free loop: the
    controller's step from its inner model's advanced state on, the hold, saturation and
    divergence test (:func:`flexarm.sim._kernel.tick_saturate`), the metrics, the input's
    jump (the slip mode after it into row Z_SLIP) and the interval constants at the held
    input. Lanes out of the loop compute too and are thrown away (their run flag is 0); the
    tick code goes to row Z_CODE for :func:`ticks` to finish the lanes that end here.

    Compiled on its own (not inlined in :func:`ticks`: a third of the compile time), with
    its buffers' views made here from the block's buffer BUF (:func:`block_views`). It
    takes only what it reads (``P`` the batch's plant vectors): a call passes its records'
    fields one by one, every sample."""
    S = LANES
    xp, C0 = protos.xp, protos.C0
    T = horizon.T
    B, Z, FB = block_views(BUF, C0)
    for l in range(w):
        x = lane_get(B, S, R_X, l, xp)
        contact = int(B[R_CONTACT * S + l])
        slip = int(B[R_SLIP * S + l])
        C = plant.lane_consts(B, l, C0, P, b0 + l, B[R_UA * S + l])
        aux = model.link(x, contact, C)
        y = lane_row(Z, Z_Y, l, NY)
        ym = lane_row(Z, Z_YM, l, NY)
        ls = lane_row(Z, Z_LS, l, NLS)
        pv = lane_row(Z, Z_PV, l, NPV)
        row = lane_row(Z, Z_ROW, l, NINTV)
        u_new = control_end(l, k, k * T, ym, FB, Z, protos)
        code, u, ua = tick_saturate(k, u_new, x, y, pv, lane_row(Z, Z_SP, l, NSP), ls, horizon)
        # tick_apply without the log (a batch keeps none): the sample into the metrics
        # unless it diverged — accumulated, then the accumulators before it put back by a
        # select (a store under the branch would keep the loop from vectorising)
        before = lane_get(Z, S, Z_MA, l, MA_PROTO)
        metrics_tick(lane_row(Z, Z_MA, l, NMA), lane_row(Z, Z_MC, l, NMC), k, T, y, u, ua, row)
        lane_select(Z, S, Z_MA, l, code != TICK_DIVERGED, lane_get(Z, S, Z_MA, l, MA_PROTO),
                    before)
        go = (Z[Z_ACT * S + l] != 0.0) & (code == TICK_CONTINUE)
        C1 = model.consts(pv, ua)
        Z[Z_SLIP * S + l] = model.input_jump(x, contact, slip, C1, aux)
        Z[Z_CODE * S + l] = code
        B[R_UA * S + l] = ua if go else B[R_UA * S + l]
        lane_select(B, S, R_C, l, go, C1, C)
        B[R_RUN * S + l] = 1.0 if go else 0.0


def _ticks(b0, w, batch, out, block, protos):
    """The samples of a block: variants b0 .. b0 + w − 1 of ``batch`` (a
    :class:`~flexarm.sim.records.BatchArrays`) into ``out``, with the scratch arrays
    ``block`` (:class:`BlockScratch`) and the lanes' types ``protos``
    (:class:`LanePrototypes`) that :func:`run_block` made."""
    S = LANES
    P, NSUB, NOISE = batch.P, batch.NSUB, batch.NOISE
    horizon = batch_horizon(batch)
    T, n_ticks, max_ev = horizon.T, horizon.n_ticks, horizon.max_ev
    CNT, N0, EVT, EVC, NEVA, evx = block.CNT, block.N0, block.EVT, block.EVC, block.NEVA, block.evx
    xp, C0 = protos.xp, protos.C0
    B, Z, FB = block_views(block.BUF, C0)
    for k in range(n_ticks + 1):
        jin = 0
        for l in range(w):  # each lane's measurement and its controller up to the inner model
            if Z[Z_ACT * S + l] == 0.0:
                continue
            i = b0 + l
            x = lane_get(B, S, R_X, l, xp)
            contact = int(B[R_CONTACT * S + l])
            slip = int(B[R_SLIP * S + l])
            C = plant.lane_consts(B, l, C0, P, i, B[R_UA * S + l])  # = consts(P[i], ua)
            aux = model.link(x, contact, C)
            y = lane_row(Z, Z_Y, l, NY)
            ym = lane_row(Z, Z_YM, l, NY)
            ls = lane_row(Z, Z_LS, l, NLS)
            model.measure(x, contact, slip, C, aux, y)
            sense(y, ym, lane_row(Z, Z_SP, l, NSP), NOISE[i], k, ls[LS_THM_PREV], T)
            ls[LS_THM_PREV] = ym[Y_THM]
            jin = max2(jin, control_begin(l, k, k * T, ym, FB, Z, protos))
        inner_lockstep(jin, w, FB, Z, block, protos)  # (block.evx: empty, only counted)
        sample_end_lanes(k, w, b0, block.BUF, P, horizon, protos)
        jmax = 0
        for l in range(w):  # the lanes that end at this sample; the others' input jump
            if Z[Z_ACT * S + l] == 0.0:
                continue
            i = b0 + l
            code = int(Z[Z_CODE * S + l])
            contact = int(B[R_CONTACT * S + l])
            slip = int(B[R_SLIP * S + l])
            if code == TICK_DIVERGED:
                _finish_lane(Z, l, out, i, RunEnd(STATUS_DIVERGED, k - 1, contact, slip),
                             n_ticks, NEVA[l], lane_get(B, S, R_X, l, xp))
                continue
            if code == TICK_LAST:
                _finish_lane(Z, l, out, i, RunEnd(STATUS_COMPLETED, n_ticks, contact, slip),
                             n_ticks, NEVA[l], lane_get(B, S, R_X, l, xp))
                continue
            n_ev = NEVA[l]
            N0[l] = n_ev[0]
            new_slip = int(Z[Z_SLIP * S + l])
            if new_slip != slip:
                B[R_SLIP * S + l] = new_slip
                plant.record_event(k * T, np.int64(EV_BREAKAWAY), lane_get(B, S, R_X, l, xp),
                                   EVT[l], EVC[l], evx, n_ev)
            CNT[l] = 0
            jmax = max2(jmax, NSUB[i])
        if jmax == 0:
            break
        t0 = k * T
        for j in range(jmax):
            if plant.substep_lanes(j, w, B, C0, P, b0, xp) == 0:
                continue
            for l in range(w):  # the scalar located-event path, for the flagged lanes
                if B[R_FLAG * S + l] == 0.0:
                    continue
                i = b0 + l
                n_ev = NEVA[l]
                before = n_ev[0] + n_ev[1]
                rc = plant.substep_located(B, l, model.consts(P[i], B[R_UA * S + l]), t0, j,
                                           EVT[l], EVC[l], evx, n_ev, max_ev - CNT[l], xp)
                CNT[l] += n_ev[0] + n_ev[1] - before
                if rc:
                    B[R_RUN * S + l] = -1.0  # failed: masked for the rest of the interval
        for l in range(w):
            run = B[R_RUN * S + l]
            if run == 0.0:
                continue
            i = b0 + l
            n_ev = NEVA[l]
            metrics_events(lane_row(Z, Z_MA, l, NMA), EVT[l], EVC[l], N0[l], n_ev[0])
            n_ev[0] = 0
            if run < 0.0:
                end = RunEnd(STATUS_FAILED, k, int(B[R_CONTACT * S + l]),
                             int(B[R_SLIP * S + l]))
                _finish_lane(Z, l, out, i, end, n_ticks, n_ev, lane_get(B, S, R_X, l, xp))
            B[R_RUN * S + l] = 0.0


#: The sample loop of a block, compiled without reference counting when the model's
#: constants are plain floats (nothing in it allocates then): every per-lane row it hands
#: to the controller, the sensor and the metrics is a view, and counting references on
#: each would cost more than the plant's vectorised sub-steps (measured: ≈ 0.1 µs per
#: lane and sample). A model whose constants carry arrays (the beam) allocates them in
#: the loop and keeps reference counting.
_CONSTANTS = returned_type(model.consts, (types.float64[::1], types.float64))
NRT_FREE = _CONSTANTS is not None and float_count(_CONSTANTS) is not None
sample_end_lanes = njit(cache=True, **nrt_option(not NRT_FREE), error_model="numpy",
                        lane_loop=True)(_sample_end_lanes)
ticks = njit(cache=True, **nrt_option(not NRT_FREE), error_model="numpy", lane_loop=True)(
    _ticks)


# nogil: a study prepares its next chunk meanwhile
@njit(cache=True, parallel=True, nogil=True, entry=True)
def lockstep_batch(batch, out, lanes):
    """:func:`flexarm.sim._loop.closed_loop_batch` in blocks of ``lanes`` ≤ :data:`LANES`
    variants (the last block may be shorter), the blocks spread over numba's threads; each
    block writes only its own rows, so the result depends neither on the thread count nor
    on ``lanes``."""
    n = batch.P.shape[0]
    nb = (n + lanes - 1) // lanes
    for b in prange(nb):
        b0 = b * lanes
        run_block(b0, min2(lanes, n - b0), batch, out)


@njit(cache=True, nogil=True, entry=True)
def lockstep_batch_serial(batch, out, lanes):
    """:func:`lockstep_batch` on the calling thread only, without the GIL."""
    n = batch.P.shape[0]
    for b0 in range(0, n, lanes):
        run_block(b0, min2(lanes, n - b0), batch, out)
