"""Fixed-step RK4 between samples with located mode changes, over a link model's hooks.

Written once for every link model. This module, as it stands, is the instance for the
lumped model (:mod:`flexarm.plant.lumped`); :mod:`flexarm.sim._codegen` writes the
instance for any other model by replacing the block of hook imports below, so each
model's loop is compiled with its hooks inlined (no dispatch, no copy of the physics).

The state is a tuple of NX scalars (registers, not arrays). Within each sub-step the
model's event functions are watched; a sign change is located by the Illinois method on
the RK4 step length itself (every trial is a fresh RK4 step from the sub-step start), so
the state at the event is the integrator's own state there, not an interpolation.
"""

from __future__ import annotations

import numpy as np
from numba.extending import overload

from .. import _numba_internals
from .._jit import INLINE_IN_LANES, njit
from .._tuples import axpy, into_array, rk4_sum
from ..kernel.lanes import LANES, float_count, lane_get, lane_put, lane_select
from .layout import MODE_CONTACT, MODE_SLIP

# --- hooks: flexarm.kernel.codegen replaces the lines from here to the end marker ---
from . import lumped as model

NX = 6
# --- end of hooks ---

to_fixed_tuple = _numba_internals.to_fixed_tuple()
NEV = model.NEV
EVENT_TOL = model.EVENT_TOL
#: Event location stops when the bracket is shorter than this [s].
EVENT_TIME_TOL = 1e-13


@njit(cache=True, inline=INLINE_IN_LANES)
def record_event(t, code, x, ev_t, ev_code, ev_x, n_ev):
    """Append event ``code`` at time t with state x to the log at index n_ev[0]; an event
    beyond the log's capacity len(ev_t) is counted in n_ev[1]. ``ev_x`` holds the states
    flat (row k at ev_x[k·NX:(k+1)·NX]) and may be shorter (then states are not kept).
    n_ev may be an integer or a float array (the lockstep batch's fictitious-arm lanes
    count in their float state; the single-run arm counts in int64, as the plant does)."""
    k = int(n_ev[0])
    if k < ev_t.shape[0]:
        ev_t[k] = t
        ev_code[k] = code
        if (k + 1) * NX <= ev_x.shape[0]:
            for i in range(NX):
                ev_x[k * NX + i] = x[i]
        n_ev[0] = k + 1
    else:
        n_ev[1] += 1


@njit(cache=True, inline=INLINE_IN_LANES)
def illinois(lo, hi, g_lo, g_hi, side, tm, gm):
    """One Illinois update of the bracket [lo, hi] with g(tm) = gm; returns it and whether
    gm is exactly zero (the event time is found)."""
    if gm > 0.0:
        lo = tm
        g_lo = gm
        if side == 1:
            g_hi *= 0.5
        side = 1
    else:
        hi = tm
        g_hi = gm
        if side == -1:
            g_lo *= 0.5
        side = -1
    return lo, hi, g_lo, g_hi, side, gm == 0.0


@njit(cache=True, inline=INLINE_IN_LANES)
def rk4(x, a, contact, slip, C, h):
    """One classical RK4 step of length h from x, its first stage a = f(x) given."""
    hh = 0.5 * h
    xb = axpy(x, hh, a)
    b = model.deriv(xb, contact, slip, C, model.link(xb, contact, C))
    xc = axpy(x, hh, b)
    c = model.deriv(xc, contact, slip, C, model.link(xc, contact, C))
    xd = axpy(x, h, c)
    d = model.deriv(xd, contact, slip, C, model.link(xd, contact, C))
    return rk4_sum(x, h / 6.0, a, b, c, d)


@njit(cache=True)
def locate(ev, x, a, contact, slip, C, h, g_lo, g_hi):
    """Step length in (0, h] at which event ``ev`` fires (the 'after' end of the bracket)."""
    lo = 0.0
    hi = h
    side = np.int64(0)  # not a literal 0: illinois would be compiled for it as well
    for _ in range(100):
        if hi - lo <= EVENT_TIME_TOL:
            break
        tm = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        if not (lo < tm < hi):
            tm = 0.5 * (lo + hi)
        y = rk4(x, a, contact, slip, C, tm)
        gm = model.events(y, contact, slip, C, model.link(y, contact, C))[ev]
        lo, hi, g_lo, g_hi, side, exact = illinois(lo, hi, g_lo, g_hi, side, tm, gm)
        if exact:
            break
    return hi


@njit(cache=True)
def advance_c(x, contact, slip, C, t0, dt, nsub, ev_t, ev_code, ev_x, n_ev, max_ev):
    """Integrate over [t0, t0 + dt] with the interval constants C (input held), locating
    events; returns (x, contact, slip, link outputs of the final state, rc).

    Events are appended by :func:`record_event` with the state where the event function
    crossed zero. ``rc`` is 0, or 1 when more than ``max_ev`` events occurred within this
    interval (a Zeno-like cascade; the interval is left unfinished).
    """
    h = dt / nsub
    count = 0
    aux = model.link(x, contact, C)
    g0 = model.events(x, contact, slip, C, aux)
    a = model.deriv(x, contact, slip, C, aux)
    rc = 0
    for j in range(nsub):
        ta = t0 + j * h
        done = 0.0
        while True:
            rem = h - done
            y = rk4(x, a, contact, slip, C, rem)
            aux_y = model.link(y, contact, C)
            g1 = model.events(y, contact, slip, C, aux_y)
            first = np.int64(-1)
            tfirst = rem
            for i in range(NEV):
                ga = g0[i]
                gb = g1[i]
                if gb <= 0.0 and (ga > 0.0 or gb < -EVENT_TOL[i]):
                    if ga >= 0.0:
                        # ga = 0: the step starts on the switching surface (e.g. a stop just
                        # applied); the crossing is inside the step, not at its start —
                        # applying it at once would repeat the same event forever (Zeno)
                        tau = locate(i, x, a, contact, slip, C, rem, ga, gb)
                    else:
                        tau = 0.0  # already past zero at the step start: apply now
                    if first == -1 or tau < tfirst:
                        first = i
                        tfirst = tau
            if first == -1:
                x = y
                aux = aux_y
                g0 = g1
                a = model.deriv(x, contact, slip, C, aux)
                break
            if tfirst > 0.0:
                x = rk4(x, a, contact, slip, C, tfirst)
            ev = np.int64(first)  # int64 on every path (never Literal[int](-1))
            record_event(ta + done + tfirst, ev, x, ev_t, ev_code, ev_x, n_ev)
            x, contact, slip = model.reset(ev, x, contact, slip, C)
            aux = model.link(x, contact, C)
            g0 = model.events(x, contact, slip, C, aux)
            a = model.deriv(x, contact, slip, C, aux)
            count += 1
            if count > max_ev:
                rc = 1
                break
            done += tfirst
            if h - done <= 1e-15 * h:
                break
        if rc:
            break
    return x, contact, slip, aux, rc


# ------------------------------------------------ lanes (the lockstep batch, _lockstep.py)
# rows of a block's buffer B (slot r of lane l at B[r·LANES + l], :mod:`flexarm.kernel.lanes`):
# the state, the mode (as floats), the run flag of the interval (1 running, 0 not, −1
# failed in it), the lane's sub-step count and length, the event flag of a sub-step, the
# held input, then the interval constants when they are all floats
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


@njit(cache=True, inline=INLINE_IN_LANES)
def fires(g0, g1):
    """Whether any event fires over a step with event functions g0 at its start and g1 at
    its end: the firing rule of :func:`advance_c`, without branches."""
    f = False
    for i in range(NEV):
        ga = g0[i]
        gb = g1[i]
        f = f | ((gb <= 0.0) & ((ga > 0.0) | (gb < -EVENT_TOL[i])))
    return f


@njit(cache=True, error_model="numpy", lane_loop=True)
def substep_lanes(j, w, B, C0, P, b0, xp):
    """Sub-step j of lanes 0 .. w − 1 of a block: lanes that run it (run flag 1 and j below
    their sub-step count) and see no event take it (their state updated in B); those that
    see one are flagged (row R_FLAG, state kept) for :func:`substep_located`. Returns the
    number flagged. The loop over lanes is branch-free and touches only B (and, for a
    model whose constants are not all floats, P): LLVM vectorises it.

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
        y = rk4(x, a, contact, slip, C, B[R_H * LANES + l])
        g1 = model.events(y, contact, slip, C, model.link(y, contact, C))
        run = (B[R_RUN * LANES + l] > 0.0) & (j < B[R_NS * LANES + l])
        fire = fires(g0, g1)
        lane_select(B, LANES, R_X, l, run & (not fire), y, x)
        f = run & fire
        B[R_FLAG * LANES + l] = 1.0 if f else 0.0
        n += f
    return n


@njit(cache=True, inline=INLINE_IN_LANES)
def substep_located(B, l, C, t0, j, ev_t, ev_code, ev_x, n_ev, max_ev, xp):
    """Sub-step j of lane l alone, through the scalar located-event path: :func:`advance_c`
    over exactly [t0 + j·h, t0 + (j + 1)·h] (one sub-step of length h, the very
    expressions of the single run's sub-step j), its state and mode back into B. Returns
    advance_c's rc."""
    S = LANES
    h = B[R_H * S + l]
    x, contact, slip, aux, rc = advance_c(
        lane_get(B, S, R_X, l, xp), int(B[R_CONTACT * S + l]), int(B[R_SLIP * S + l]), C,
        t0 + j * h, h, np.int64(1), ev_t, ev_code, ev_x, n_ev, max_ev)  # not a literal 1:
    # advance_c would be compiled again, specialised on it (also below and in its callers)
    lane_put(B, S, R_X, l, x)
    B[R_CONTACT * S + l] = contact
    B[R_SLIP * S + l] = slip
    return rc


# ------------------------------------------------------------ array forms (Python side)
@njit(cache=True, inline=INLINE_IN_LANES)
def load(x):
    """The state tuple of array x."""
    return to_fixed_tuple(x, NX)


@njit(cache=True)
def advance(x, mode, u, p, t0, dt, nsub, ev_t, ev_code, ev_x, n_ev, max_ev):
    """:func:`advance_c` on an array state and mode (updated in place) with input u."""
    xt, contact, slip, aux, rc = advance_c(load(x), mode[MODE_CONTACT], mode[MODE_SLIP],
                                           model.consts(p, u), t0, dt, nsub, ev_t, ev_code,
                                           ev_x, n_ev, max_ev)
    into_array(xt, x)
    mode[MODE_CONTACT] = contact
    mode[MODE_SLIP] = slip
    return rc


@njit(cache=True)
def rhs(x, mode, u, p, dx):
    """ẋ = f(x, mode, u) into dx."""
    C = model.consts(p, u)
    xt = load(x)
    into_array(model.deriv(xt, mode[MODE_CONTACT], mode[MODE_SLIP], C,
                           model.link(xt, mode[MODE_CONTACT], C)), dx)


@njit(cache=True, entry=True)  # from Python: a plant's rates
def rest_jacobians(P, h, out):
    """Forward-difference Jacobians of ẋ at rest (x = 0, u = 0) of every plant vector P[i],
    free and in contact, slipping: out[i, contact] (columns j: (f(h e_j) − f(0))/h). The
    fastest rate of the automatic sub-steps (:func:`flexarm.plant.model.fastest_rates`)."""
    n = out.shape[2]
    x = np.zeros(n)
    f0 = np.zeros(n)
    fj = np.zeros(n)
    mode = np.zeros(2, dtype=np.int64)
    for i in range(P.shape[0]):
        p = P[i]
        for contact in range(2):
            mode[MODE_CONTACT] = contact
            mode[MODE_SLIP] = 1
            rhs(x, mode, 0.0, p, f0)
            for j in range(n):
                x[j] = h  # 0 + h
                rhs(x, mode, 0.0, p, fj)
                x[j] = 0.0
                for r in range(n):
                    out[i, contact, r, j] = (fj[r] - f0[r]) / h


@njit(cache=True)
def event_values(x, mode, u, p, g):
    """The event functions into g (fire on > 0 → ≤ 0)."""
    C = model.consts(p, u)
    xt = load(x)
    e = model.events(xt, mode[MODE_CONTACT], mode[MODE_SLIP], C,
                     model.link(xt, mode[MODE_CONTACT], C))
    for i in range(NEV):
        g[i] = e[i]


@njit(cache=True)
def apply_event(ev, x, mode, u, p):
    """State and mode after event ev, in place."""
    xt, contact, slip = model.reset(ev, load(x), mode[MODE_CONTACT], mode[MODE_SLIP],
                                    model.consts(p, u))
    into_array(xt, x)
    mode[MODE_CONTACT] = contact
    mode[MODE_SLIP] = slip


@njit(cache=True)
def initial_mode(x, p, mode):
    model.initial_mode(x, p, mode)


@njit(cache=True)
def outputs(x, mode, p, y):
    """The true plant signals into y (layout ``Y_*``)."""
    C = model.consts(p, 0.0)
    xt = load(x)
    model.measure(xt, mode[MODE_CONTACT], mode[MODE_SLIP], C,
                  model.link(xt, mode[MODE_CONTACT], C), y)


@njit(cache=True)
def update_mode_for_input(x, mode, u, p):
    """At a sample instant the held input jumps to u: a stuck motor may break away.
    Returns True when the slip mode changed."""
    C = model.consts(p, u)
    xt = load(x)
    contact = mode[MODE_CONTACT]
    slip = model.input_jump(xt, contact, mode[MODE_SLIP], C, model.link(xt, contact, C))
    if slip != mode[MODE_SLIP]:
        mode[MODE_SLIP] = slip
        return True
    return False


@njit(cache=True)
def record_event_array(t, code, x, ev_t, ev_code, ev_x, n_ev):
    """:func:`record_event` with an array state."""
    record_event(t, code, load(x), ev_t, ev_code, ev_x, n_ev)
