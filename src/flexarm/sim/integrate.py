"""Fixed-step RK4 between samples with located mode changes (compiled).

Within each sub-step the event functions of :func:`flexarm.plant.model.event_values`
are watched; a sign change is located by the Illinois method on the RK4 step
length itself (every trial is a fresh RK4 step from the sub-step start), so the
state at the event is the integrator's own state there, not an interpolation.
"""

from __future__ import annotations

from .._jit import njit
from ..plant.layout import (
    MODE_CONTACT,
    MODE_SLIP,
    NEV,
    P_BILATERAL,
    P_C,
    P_GC,
    P_J,
    P_K,
    P_KE,
    P_KIND,
    P_L,
    P_LAM,
    P_M,
    P_MI11,
    P_MI12,
    P_MI21,
    P_MI22,
    P_N,
    P_STICK_LAW,
    P_TAU,
    P_THE,
    P_V,
    P_VE,
    PLANT_LUMPED,
)
from ..plant.lumped import link_consts, link_outputs_k
from ..plant.model import apply_event, event_values, rhs

#: Event location stops when the bracket is shorter than this [s].
EVENT_TIME_TOL = 1e-13

@njit(cache=True, inline="always")
def record_event(t, code, ev_t, ev_code, n_ev):
    """Append event ``code`` at time t to the log (index n_ev[0]; overflow counted in n_ev[1])."""
    k = n_ev[0]
    if k < ev_t.shape[0]:
        ev_t[k] = t
        ev_code[k] = code
        n_ev[0] = k + 1
    else:
        n_ev[1] += 1


@njit(cache=True, inline="always")
def _illinois(lo, hi, g_lo, g_hi, side, tm, gm):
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


#: workspace rows used by :func:`advance`
W_ROWS = 9
#: row of the event workspace g where the lumped plant's :func:`advance` leaves the link
#: outputs (θ̇c, F_e, Γ_l) of its final state
G_LINK = 2


@njit(cache=True)
def rk4_step(x, mode, u, p, h, xout, w):
    """One classical RK4 step of length h from x into xout (w: ≥ 5 work rows)."""
    k1 = w[0]
    k2 = w[1]
    k3 = w[2]
    k4 = w[3]
    xt = w[4]
    n = x.shape[0]
    rhs(x, mode, u, p, k1)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k1[i]
    rhs(xt, mode, u, p, k2)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k2[i]
    rhs(xt, mode, u, p, k3)
    for i in range(n):
        xt[i] = x[i] + h * k3[i]
    rhs(xt, mode, u, p, k4)
    for i in range(n):
        xout[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def _locate(ev, x, mode, u, p, h, g_lo, g_hi, w, g):
    """Step length in (0, h] at which event ``ev`` fires (the 'after' end of the bracket)."""
    lo = 0.0
    hi = h
    side = 0
    xt = w[5]
    for _ in range(100):
        if hi - lo <= EVENT_TIME_TOL:
            break
        tm = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        if not (lo < tm < hi):
            tm = 0.5 * (lo + hi)
        rk4_step(x, mode, u, p, tm, xt, w)
        event_values(xt, mode, u, p, g)
        gm = g[ev]
        lo, hi, g_lo, g_hi, side, exact = _illinois(lo, hi, g_lo, g_hi, side, tm, gm)
        if exact:
            break
    return hi


# ---------------------------------------------------------------------------------------
# The lumped plant's hot path: the same arithmetic as plant/lumped.py (rhs, event_values)
# operation for operation — so bit for bit the same numbers — with the state in local
# scalars instead of work-array rows, the parameter products hoisted out of the RK4 stages
# (each formed exactly as lumped.py forms it, so the hoisting is exact) and the link
# outputs at a step's end shared by its event test and the next step's first stage.
# Any other plant kind goes through the generic functions of plant/model.py.


@njit(cache=True)
def _lumped_consts(p, u):
    """link_consts of the plant, then the motor's products (18..23), formed as lumped.py
    forms them."""
    n = p[P_N]
    link = link_consts(p[P_M], p[P_L], p[P_C], p[P_TAU], p[P_KE], p[P_VE], p[P_THE],
                       p[P_LAM], p[P_MI11], p[P_MI12], p[P_MI21], p[P_MI22])
    motor = (p[P_K] * n * u,  # 18 K n u of motor_accel and stick_margin
             p[P_V] * n * n,  # 19
             p[P_GC],  # 20
             p[P_J] * n * n,  # 21
             p[P_BILATERAL],  # 22
             p[P_STICK_LAW])  # 23
    return link + motor  # one flat tuple


@njit(cache=True, inline="always")
def _lumped_deriv(x1, x3, x5, contact, slip, C, ddtht, dthc, gl):
    """ẋ of lumped.rhs from the link outputs."""
    if slip != 0:
        d0 = x1
        d1 = (C[18] - C[19] * x1 - C[20] * slip - gl) / C[21]
    else:
        d0 = 0.0
        d1 = 0.0
    if contact:
        d5 = dthc
    else:
        d5 = -x5 * C[16] / C[17]
    return d0, d1, x3, ddtht, dthc, d5


@njit(cache=True, inline="always")
def _lumped_rhs(x0, x1, x2, x3, x4, x5, contact, slip, C):
    ddtht, dthc, fe, gl = link_outputs_k(x0, x1, x2, x3, x4, contact, C)
    return _lumped_deriv(x1, x3, x5, contact, slip, C, ddtht, dthc, gl)


@njit(cache=True, inline="always")
def _lumped_events(x1, x4, x5, contact, slip, C, fe, gl):
    """lumped.event_values from the link outputs."""
    g0 = 1.0
    g1 = 1.0
    g2 = 1.0
    g3 = 1.0
    if contact == 0:
        g0 = C[10] + x5 - x4
    elif C[22] == 0.0:
        g1 = fe
    if C[20] > 0.0:
        if slip != 0:
            g2 = slip * x1
        else:
            drive = C[18]
            net = abs(drive - gl)
            if C[23] == 1.0:
                g3 = C[20] - min(abs(drive), net)
            else:
                g3 = C[20] - net
    return g0, g1, g2, g3


@njit(cache=True, inline="always")
def _lumped_rk4(x0, x1, x2, x3, x4, x5, a0, a1, a2, a3, a4, a5, contact, slip, C, h):
    """rk4_step with the first stage (a0..a5 = f(x)) given."""
    hh = 0.5 * h
    b0, b1, b2, b3, b4, b5 = _lumped_rhs(x0 + hh * a0, x1 + hh * a1, x2 + hh * a2,
                                         x3 + hh * a3, x4 + hh * a4, x5 + hh * a5,
                                         contact, slip, C)
    c0, c1, c2, c3, c4, c5 = _lumped_rhs(x0 + hh * b0, x1 + hh * b1, x2 + hh * b2,
                                         x3 + hh * b3, x4 + hh * b4, x5 + hh * b5,
                                         contact, slip, C)
    d0, d1, d2, d3, d4, d5 = _lumped_rhs(x0 + h * c0, x1 + h * c1, x2 + h * c2,
                                         x3 + h * c3, x4 + h * c4, x5 + h * c5,
                                         contact, slip, C)
    h6 = h / 6.0
    return (x0 + h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0),
            x1 + h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
            x2 + h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
            x3 + h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
            x4 + h6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4),
            x5 + h6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5))


@njit(cache=True, inline="always")
def _pick(i, g0, g1, g2, g3):
    if i == 0:
        return g0
    if i == 1:
        return g1
    if i == 2:
        return g2
    return g3


@njit(cache=True)
def _lumped_locate(ev, x0, x1, x2, x3, x4, x5, a0, a1, a2, a3, a4, a5, contact, slip, C, h,
                   g_lo, g_hi):
    """_locate for the lumped plant (a0..a5 = f(x) at the bracket start)."""
    lo = 0.0
    hi = h
    side = 0
    for _ in range(100):
        if hi - lo <= EVENT_TIME_TOL:
            break
        tm = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        if not (lo < tm < hi):
            tm = 0.5 * (lo + hi)
        y0, y1, y2, y3, y4, y5 = _lumped_rk4(x0, x1, x2, x3, x4, x5, a0, a1, a2, a3, a4, a5,
                                             contact, slip, C, tm)
        ddtht, dthc, fe, gl = link_outputs_k(y0, y1, y2, y3, y4, contact, C)
        e0, e1, e2, e3 = _lumped_events(y1, y4, y5, contact, slip, C, fe, gl)
        gm = _pick(ev, e0, e1, e2, e3)
        lo, hi, g_lo, g_hi, side, exact = _illinois(lo, hi, g_lo, g_hi, side, tm, gm)
        if exact:
            break
    return hi


@njit(cache=True)
def _advance_lumped(x, mode, u, p, t0, dt, nsub, tol, g, ev_t, ev_code, n_ev, max_ev):
    """:func:`advance` for the lumped plant (same steps, same numbers).

    Leaves (θ̇c, F_e, Γ_l) of the final state and mode in g[2, 0:3] (:data:`G_LINK`): the
    kernel's measurement at the next sample reuses them.
    """
    C = _lumped_consts(p, u)
    h = dt / nsub
    x0 = x[0]
    x1 = x[1]
    x2 = x[2]
    x3 = x[3]
    x4 = x[4]
    x5 = x[5]
    contact = mode[MODE_CONTACT]
    slip = mode[MODE_SLIP]
    tol0 = tol[0]
    tol1 = tol[1]
    tol2 = tol[2]
    tol3 = tol[3]
    count = 0
    # link outputs at the current state: its events and the first RK4 stage
    ddtht, dthc, fe, gl = link_outputs_k(x0, x1, x2, x3, x4, contact, C)
    g00, g01, g02, g03 = _lumped_events(x1, x4, x5, contact, slip, C, fe, gl)
    a0, a1, a2, a3, a4, a5 = _lumped_deriv(x1, x3, x5, contact, slip, C, ddtht, dthc, gl)
    rc = 0
    for j in range(nsub):
        ta = t0 + j * h
        done = 0.0
        while True:
            rem = h - done
            y0, y1, y2, y3, y4, y5 = _lumped_rk4(x0, x1, x2, x3, x4, x5, a0, a1, a2, a3, a4,
                                                 a5, contact, slip, C, rem)
            ddtht, dthc, fe, gl = link_outputs_k(y0, y1, y2, y3, y4, contact, C)
            g10, g11, g12, g13 = _lumped_events(y1, y4, y5, contact, slip, C, fe, gl)
            first = -1
            tfirst = rem
            for i in range(NEV):
                if i == 0:
                    ga, gb, ti = g00, g10, tol0
                elif i == 1:
                    ga, gb, ti = g01, g11, tol1
                elif i == 2:
                    ga, gb, ti = g02, g12, tol2
                else:
                    ga, gb, ti = g03, g13, tol3
                if gb <= 0.0 and (ga > 0.0 or gb < -ti):
                    if ga >= 0.0:
                        tau = _lumped_locate(i, x0, x1, x2, x3, x4, x5, a0, a1, a2, a3, a4,
                                             a5, contact, slip, C, rem, ga, gb)
                    else:
                        tau = 0.0
                    if first == -1 or tau < tfirst:
                        first = i
                        tfirst = tau
            if first == -1:
                x0, x1, x2, x3, x4, x5 = y0, y1, y2, y3, y4, y5
                g00, g01, g02, g03 = g10, g11, g12, g13
                a0, a1, a2, a3, a4, a5 = _lumped_deriv(x1, x3, x5, contact, slip, C, ddtht,
                                                       dthc, gl)
                break
            if tfirst > 0.0:
                x0, x1, x2, x3, x4, x5 = _lumped_rk4(x0, x1, x2, x3, x4, x5, a0, a1, a2, a3,
                                                     a4, a5, contact, slip, C, tfirst)
            x[0] = x0
            x[1] = x1
            x[2] = x2
            x[3] = x3
            x[4] = x4
            x[5] = x5
            mode[MODE_CONTACT] = contact
            mode[MODE_SLIP] = slip
            apply_event(first, x, mode, u, p)
            x0 = x[0]
            x1 = x[1]
            x2 = x[2]
            x3 = x[3]
            x4 = x[4]
            x5 = x[5]
            contact = mode[MODE_CONTACT]
            slip = mode[MODE_SLIP]
            ddtht, dthc, fe, gl = link_outputs_k(x0, x1, x2, x3, x4, contact, C)
            g00, g01, g02, g03 = _lumped_events(x1, x4, x5, contact, slip, C, fe, gl)
            a0, a1, a2, a3, a4, a5 = _lumped_deriv(x1, x3, x5, contact, slip, C, ddtht, dthc,
                                                   gl)
            record_event(ta + done + tfirst, first, ev_t, ev_code, n_ev)
            count += 1
            if count > max_ev:
                rc = 1
                break
            done += tfirst
            if h - done <= 1e-15 * h:
                break
        if rc:
            break
    g[G_LINK, 0] = dthc
    g[G_LINK, 1] = fe
    g[G_LINK, 2] = gl
    x[0] = x0
    x[1] = x1
    x[2] = x2
    x[3] = x3
    x[4] = x4
    x[5] = x5
    mode[MODE_CONTACT] = contact
    mode[MODE_SLIP] = slip
    return rc


@njit(cache=True)
def advance(x, mode, u, p, t0, dt, nsub, tol, w, g, ev_t, ev_code, n_ev, max_ev):
    """Integrate the plant over [t0, t0 + dt] with input u held, locating events.

    ``x`` and ``mode`` are updated in place. Events are appended to ev_t/ev_code
    (index n_ev[0], capacity len(ev_t); overflow is counted in n_ev[1]).
    ``tol[i]`` is how far past zero event i may be seen without a bracket before it
    is applied late. Returns 0, or 1 when more than ``max_ev`` events occurred
    within this interval (a Zeno-like cascade).
    """
    if p[P_KIND] == PLANT_LUMPED:
        return _advance_lumped(x, mode, u, p, t0, dt, nsub, tol, g, ev_t, ev_code, n_ev,
                               max_ev)
    h = dt / nsub
    g0 = g[0]
    g1 = g[1]
    gs = g[2]
    x1 = w[6]
    x2 = w[7]
    count = 0
    nx = x.shape[0]
    event_values(x, mode, u, p, g0)
    for j in range(nsub):
        ta = t0 + j * h
        done = 0.0
        while True:
            rem = h - done
            rk4_step(x, mode, u, p, rem, x1, w)
            event_values(x1, mode, u, p, g1)
            first = -1
            tfirst = rem
            for i in range(NEV):
                if g1[i] <= 0.0 and (g0[i] > 0.0 or g1[i] < -tol[i]):
                    if g0[i] >= 0.0:
                        # g0 = 0: the step starts on the switching surface (e.g. a stop just
                        # applied); the crossing is inside the step, not at its start —
                        # applying it at once would repeat the same event forever (Zeno)
                        tau = _locate(i, x, mode, u, p, rem, g0[i], g1[i], w, gs)
                    else:
                        tau = 0.0  # already past zero at the step start: apply now
                    if first == -1 or tau < tfirst:
                        first = i
                        tfirst = tau
            if first == -1:
                for i in range(nx):
                    x[i] = x1[i]
                for i in range(NEV):
                    g0[i] = g1[i]  # the end of this step starts the next one
                break
            if tfirst > 0.0:
                rk4_step(x, mode, u, p, tfirst, x2, w)
                for i in range(nx):
                    x[i] = x2[i]
            apply_event(first, x, mode, u, p)
            event_values(x, mode, u, p, g0)
            record_event(ta + done + tfirst, first, ev_t, ev_code, n_ev)
            count += 1
            if count > max_ev:
                return 1
            done += tfirst
            if h - done <= 1e-15 * h:
                break
    return 0
