"""The checking path: the same model functions integrated by SciPy with exact events.

Between samples the plant is integrated by :func:`scipy.integrate.solve_ivp`
(DOP853, tight tolerances) with the event functions of
:func:`flexarm.plant.model.event_values` as terminal events (direction −1),
restarting after each mode switch. It is slow (one ``solve_ivp`` call per sample
and per event) and exists to validate the compiled path.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..plant.layout import NEV
from ..plant.model import apply_event, event_values, rhs
from .integrate import record_event


class CheckingIntegrator:
    """``advance`` with the signature of the compiled one, backed by ``solve_ivp``."""

    def __init__(self, rtol: float = 1e-11, atol: float = 1e-13, method: str = "DOP853"):
        self.rtol = rtol
        self.atol = atol
        self.method = method

    def advance(self, x, mode, u, p, t0, dt, nsub, tol, w, g, ev_t, ev_code, n_ev, max_ev):
        t_end = t0 + dt
        t = t0
        count = 0
        gbuf = np.zeros(NEV)
        dx = np.zeros(x.shape[0])

        def fun(_t, y):
            rhs(y, mode, u, p, dx)
            return dx.copy()

        def make_event(i):
            def ev(_t, y):
                event_values(y, mode, u, p, gbuf)
                return gbuf[i]

            ev.terminal = True
            ev.direction = -1
            return ev

        events = [make_event(i) for i in range(NEV)]
        while t < t_end:
            sol = solve_ivp(fun, (t, t_end), x.copy(), method=self.method, rtol=self.rtol,
                            atol=self.atol, events=events)
            if sol.status == -1:
                raise RuntimeError(f"solve_ivp failed at t = {t!r}: {sol.message}")
            if sol.status == 1:
                fired = [(te[0], i) for i, te in enumerate(sol.t_events) if te.size]
                te, i = min(fired)
                x[:] = sol.y_events[i][0]
                apply_event(i, x, mode, u, p)
                record_event(te, i, ev_t, ev_code, n_ev)
                count += 1
                if count > max_ev:
                    return 1
                t = te
            else:
                x[:] = sol.y[:, -1]
                t = t_end
        return 0
