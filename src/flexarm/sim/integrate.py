"""Fixed-step RK4 between samples with located mode changes (compiled).

Within each sub-step the event functions of :func:`flexarm.plant.model.event_values`
are watched; a sign change is located by the Illinois method on the RK4 step
length itself (every trial is a fresh RK4 step from the sub-step start), so the
state at the event is the integrator's own state there, not an interpolation.
"""

from __future__ import annotations

from .._jit import njit
from ..plant.layout import NEV
from ..plant.model import apply_event, event_values, rhs

#: Event location stops when the bracket is shorter than this [s].
EVENT_TIME_TOL = 1e-13

#: workspace rows used by :func:`advance`
W_ROWS = 9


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
            if gm == 0.0:
                break
    return hi


@njit(cache=True)
def advance(x, mode, u, p, t0, dt, nsub, tol, w, g, ev_t, ev_code, n_ev, max_ev):
    """Integrate the plant over [t0, t0 + dt] with input u held, locating events.

    ``x`` and ``mode`` are updated in place. Events are appended to ev_t/ev_code
    (index n_ev[0], capacity len(ev_t); overflow is counted in n_ev[1]).
    ``tol[i]`` is how far past zero event i may be seen without a bracket before it
    is applied late. Returns 0, or 1 when more than ``max_ev`` events occurred
    within this interval (a Zeno-like cascade).
    """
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
            k = n_ev[0]
            if k < ev_t.shape[0]:
                ev_t[k] = ta + done + tfirst
                ev_code[k] = first
                n_ev[0] = k + 1
            else:
                n_ev[1] += 1
            count += 1
            if count > max_ev:
                return 1
            done += tfirst
            if h - done <= 1e-15 * h:
                break
    return 0
