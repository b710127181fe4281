"""The lockstep batch kernel: variants in blocks of W lanes, the plant's sub-steps vectorised.

Written once, as :mod:`flexarm.sim._loop` is: this module, as it stands, is the instance for
the lumped model with the hold controller, and :mod:`flexarm.sim._codegen`
(:func:`~flexarm.sim._codegen.lockstep_module`) writes the instance for any (link model,
compiled controller) pair by replacing the block of hook imports below.

It computes what :func:`flexarm.sim._loop.closed_loop_batch` (the per-variant reference
kernel) computes, bit for bit, in another order:

* A block of W variants keeps its plant states and interval constants as structure of
  arrays (``X[slot, lane]``, ``CS[slot, lane]``, :mod:`flexarm.sim._lanes`), its modes as
  int arrays.
* Each sample, every running lane does its scalar part — measure, sense, the controller's
  step, saturation, divergence test, metrics, the input jump — through the same functions
  as the reference loop (the controller is called per lane).
* The plant then advances all lanes together, one RK4 sub-step at a time: one loop over
  the lanes (:func:`substep_lanes`, no branch that LLVM cannot turn into a select, so it
  vectorises) takes the sub-step with the model's own hooks and tests the model's event
  functions at both ends with the reference's firing rule. A lane whose event fires is
  not updated there: it redoes that sub-step alone through the scalar located-event path
  — :func:`flexarm.sim._advance.advance_c` over exactly that sub-step [t_k + j·h, t_k +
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
from numba.extending import overload

from .._jit import njit, prange
from ..plant.layout import EV_BREAKAWAY, NY, Y_THM
from ._kernel import (
    LS_THM_PREV,
    NLS,
    NSIG,
    STATUS_COMPLETED,
    STATUS_DIVERGED,
    STATUS_FAILED,
    TICK_DIVERGED,
    TICK_LAST,
    finish,
    sense,
    tick_apply,
)
from ._lanes import float_count, float_slots, lane_get, lane_put, lane_select
from ._online_metrics import metrics_events, metrics_reset

# --- hooks: flexarm.sim._codegen replaces the lines from here to the end marker ---
from . import _advance as plant
from ..control.basic import hold_step as controller_step
# --- end of hooks ---

model = plant.model
NX = plant.NX
NEV = model.NEV
EVENT_TOL = model.EVENT_TOL
#: lanes per block: the stride of the block's buffer, a compile-time constant (a block
#: may use fewer lanes, see :func:`lockstep_batch`)
LANES = 8
# rows of the block's buffer B (slot r of lane l at B[r·LANES + l]): the state, the mode
# (as floats), the lane's sub-step count and length, the run flag of the interval (1
# running, 0 not, −1 failed in it), the event flag of a sub-step, the held input, then
# the interval constants when they are all floats (:mod:`flexarm.sim._lanes`)
R_X = 0
R_CONTACT = NX
R_SLIP = NX + 1
R_RUN = NX + 2
R_NS = NX + 3
R_H = NX + 4
R_FLAG = NX + 5
R_UA = NX + 6
R_C = NX + 7


def lane_consts(B, l, proto, P, i, u):  # pragma: no cover - replaced in compiled code
    """Lane l's interval constants: its column of B when the model's constants are all
    floats, else rebuilt by the model's ``consts`` hook from its plant vector P[i] and held
    input u (a model whose constants carry arrays)."""
    raise NotImplementedError("lane_consts is for compiled code")


@overload(lane_consts, inline="always")
def _ov_lane_consts(B, l, proto, P, i, u):
    if float_count(proto) is not None:
        def impl(B, l, proto, P, i, u):
            return lane_get(B, LANES, R_C, l, proto)
    else:
        def impl(B, l, proto, P, i, u):
            return model.consts(P[i], u)
    return impl


@njit(cache=True, inline="always")
def fires(g0, g1):
    """Whether any event fires over a step with event functions g0 at its start and g1 at
    its end: the firing rule of :func:`flexarm.sim._advance.advance_c`, without branches."""
    f = False
    for i in range(NEV):
        ga = g0[i]
        gb = g1[i]
        f = f | ((gb <= 0.0) & ((ga > 0.0) | (gb < -EVENT_TOL[i])))
    return f


@njit(cache=True, error_model="numpy")
def substep_lanes(j, w, B, C0, P, b0, xp):
    """Sub-step j of lanes 0 .. w − 1 of a block: lanes that run it (run flag 1 and j below
    their sub-step count) and see no event take it (their state updated in B); those that
    see one are flagged (row R_FLAG, state kept) for the scalar path. Returns the number
    flagged. The loop over lanes is branch-free and touches only B (and, for a model whose
    constants are not all floats, P): LLVM vectorises it.

    ``error_model="numpy"``: a division by zero gives ±inf/NaN instead of raising, so
    that the loop has no exit (a masked lane may hold anything; a running lane whose
    numbers go non-finite is declared diverged at the next sample, as in the reference).
    """
    n = 0
    for l in range(w):
        x = lane_get(B, LANES, R_X, l, xp)
        contact = int(B[R_CONTACT * LANES + l])
        slip = int(B[R_SLIP * LANES + l])
        C = lane_consts(B, l, C0, P, b0 + l, B[R_UA * LANES + l])
        aux = model.link(x, contact, C)
        g0 = model.events(x, contact, slip, C, aux)
        a = model.deriv(x, contact, slip, C, aux)
        y = plant.rk4(x, a, contact, slip, C, B[R_H * LANES + l])
        g1 = model.events(y, contact, slip, C, model.link(y, contact, C))
        run = (B[R_RUN * LANES + l] > 0.0) & (j < B[R_NS * LANES + l])
        fire = fires(g0, g1)
        lane_select(B, LANES, R_X, l, run & (not fire), y, x)
        f = run & fire
        B[R_FLAG * LANES + l] = 1.0 if f else 0.0
        n += f
    return n


@njit(cache=True)
def run_block(b0, w, P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC, n_int,
              MA, INFO, XEND):
    """Variants b0 .. b0 + w − 1 (w ≤ LANES) in lockstep (rows of MA, INFO, XEND written)."""
    S = LANES
    xp = plant.load(X0[b0])  # the state's type (a tuple of NX floats)
    C0 = model.consts(P[b0], 0.0)  # the constants' type
    B = np.zeros((R_C + float_slots(C0)) * S)
    ACT = np.ones(w, dtype=np.int64)  # in the loop
    CNT = np.zeros(w, dtype=np.int64)  # events located in the current interval
    N0 = np.zeros(w, dtype=np.int64)
    Y = np.zeros((w, NY))
    YM = np.zeros((w, NY))
    LS = np.zeros((w, NLS))
    CSL = np.empty((w, CS0.shape[1]))
    ROW = np.zeros((w, n_int))
    # as the reference: the event buffer is emptied every sample and a sample fails past
    # max_ev events, so max_ev + 2 slots (with a break-away at the sample) never overflow
    EVT = np.zeros((w, max_ev + 2))
    EVC = np.zeros((w, max_ev + 2), dtype=np.int64)
    NEVA = np.zeros((w, 2), dtype=np.int64)
    evx = np.zeros(0)
    sig = np.zeros((NSIG, 0))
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
        for m in range(CS0.shape[1]):
            CSL[l, m] = CS0[i, m]
        lane_put(B, S, R_C, l, model.consts(P[i], 0.0))
        metrics_reset(MA[i])
    ticks(b0, w, P, CP, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC, MA, INFO, XEND, B, ACT,
          CNT, N0, Y, YM, LS, CSL, ROW, EVT, EVC, NEVA, evx, sig, xp, C0)


def _ticks(b0, w, P, CP, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC, MA, INFO, XEND, B,
           ACT, CNT, N0, Y, YM, LS, CSL, ROW, EVT, EVC, NEVA, evx, sig, xp, C0):
    """The samples of a block (arrays allocated by :func:`run_block`)."""
    S = LANES
    for k in range(n_ticks + 1):
        jmax = 0
        for l in range(w):
            if ACT[l] == 0:
                continue
            i = b0 + l
            p = P[i]
            x = lane_get(B, S, R_X, l, xp)
            contact = int(B[R_CONTACT * S + l])
            slip = int(B[R_SLIP * S + l])
            C = model.consts(p, B[R_UA * S + l])
            aux = model.link(x, contact, C)
            y = Y[l]
            ym = YM[l]
            ls = LS[l]
            row = ROW[l]
            model.measure(x, contact, slip, C, aux, y)
            sense(y, ym, SP[i], NOISE[i], k, ls[LS_THM_PREV], T)
            ls[LS_THM_PREV] = ym[Y_THM]
            u_new = controller_step(k, k * T, ym, CP[i], CSL[l], row)
            code, u, ua = tick_apply(k, n_ticks, T, u_new, x, y, p, SP[i], ls, div_angle, sig,
                                     row, MC[i], MA[i])
            if code == TICK_DIVERGED:
                finish(INFO[i], XEND[i], STATUS_DIVERGED, k - 1, n_ticks, NEVA[l], contact,
                        slip, x)
                ACT[l] = 0
                continue
            if code == TICK_LAST:
                finish(INFO[i], XEND[i], STATUS_COMPLETED, n_ticks, n_ticks, NEVA[l],
                        contact, slip, x)
                ACT[l] = 0
                continue
            n_ev = NEVA[l]
            N0[l] = n_ev[0]
            C = model.consts(p, ua)
            new_slip = model.input_jump(x, contact, slip, C, aux)
            if new_slip != slip:
                B[R_SLIP * S + l] = new_slip
                plant.record_event(k * T, EV_BREAKAWAY, x, EVT[l], EVC[l], evx, n_ev)
            B[R_UA * S + l] = ua
            lane_put(B, S, R_C, l, C)
            CNT[l] = 0
            B[R_RUN * S + l] = 1.0
            jmax = max(jmax, NSUB[i])
        if jmax == 0:
            break
        t0 = k * T
        for j in range(jmax):
            if substep_lanes(j, w, B, C0, P, b0, xp) == 0:
                continue
            for l in range(w):  # the scalar located-event path, for the flagged lanes
                if B[R_FLAG * S + l] == 0.0:
                    continue
                i = b0 + l
                n_ev = NEVA[l]
                before = n_ev[0] + n_ev[1]
                h = B[R_H * S + l]
                x, contact, slip, aux, rc = plant.advance_c(
                    lane_get(B, S, R_X, l, xp), int(B[R_CONTACT * S + l]),
                    int(B[R_SLIP * S + l]), model.consts(P[i], B[R_UA * S + l]),
                    t0 + j * h, h, 1, EVT[l], EVC[l], evx, n_ev, max_ev - CNT[l])
                CNT[l] += n_ev[0] + n_ev[1] - before
                lane_put(B, S, R_X, l, x)
                B[R_CONTACT * S + l] = contact
                B[R_SLIP * S + l] = slip
                if rc:
                    B[R_RUN * S + l] = -1.0  # failed: masked for the rest of the interval
        for l in range(w):
            run = B[R_RUN * S + l]
            if run == 0.0:
                continue
            i = b0 + l
            n_ev = NEVA[l]
            metrics_events(MA[i], EVT[l], EVC[l], N0[l], n_ev[0])
            n_ev[0] = 0
            if run < 0.0:
                finish(INFO[i], XEND[i], STATUS_FAILED, k, n_ticks, n_ev,
                        int(B[R_CONTACT * S + l]), int(B[R_SLIP * S + l]),
                        lane_get(B, S, R_X, l, xp))
                ACT[l] = 0
            B[R_RUN * S + l] = 0.0


def _constants_type():
    """The numba type of the model's interval constants (its ``consts`` hook's result for a
    plant-vector row), or None when it cannot be typed alone."""
    sig = (types.float64[::1], types.float64)
    try:
        model.consts.compile(sig)
    except Exception:  # pragma: no cover - a model whose consts needs more context
        return None
    for s in model.consts.nopython_signatures:
        if tuple(s.args) == sig:
            return s.return_type
    return None  # pragma: no cover


#: The sample loop of a block, compiled without reference counting when the model's
#: constants are plain floats (nothing in it allocates then): every per-lane row it hands
#: to the controller, the sensor and the metrics is a view, and counting references on
#: each would cost more than the plant's vectorised sub-steps (measured: ≈ 0.1 µs per
#: lane and sample). A model whose constants carry arrays (the beam) allocates them in
#: the loop and keeps reference counting.
NRT_FREE = _constants_type() is not None and float_count(_constants_type()) is not None
ticks = njit(cache=True, _nrt=not NRT_FREE)(_ticks)


@njit(cache=True, parallel=True)
def lockstep_batch(P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC, n_int,
                   MA, INFO, XEND, lanes):
    """:func:`flexarm.sim._loop.closed_loop_batch` in blocks of ``lanes`` ≤ :data:`LANES`
    variants (the last block may be shorter), the blocks spread over numba's threads; each
    block writes only its own rows, so the result depends neither on the thread count nor
    on ``lanes``."""
    n = P.shape[0]
    nb = (n + lanes - 1) // lanes
    for b in prange(nb):
        b0 = b * lanes
        run_block(b0, min(lanes, n - b0), P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev,
                  SP, NOISE, MC, n_int, MA, INFO, XEND)


@njit(cache=True, nogil=True)
def lockstep_batch_serial(P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev, SP, NOISE, MC,
                          n_int, MA, INFO, XEND, lanes):
    """:func:`lockstep_batch` on the calling thread only, without the GIL."""
    n = P.shape[0]
    for b0 in range(0, n, lanes):
        run_block(b0, min(lanes, n - b0), P, X0, CP, CS0, T, n_ticks, NSUB, div_angle, max_ev,
                  SP, NOISE, MC, n_int, MA, INFO, XEND)
