"""The checking path: the same model functions integrated by SciPy with exact events.

Between samples the plant is integrated by :func:`scipy.integrate.solve_ivp` (DOP853,
tight tolerances) with the link model's own event functions as terminal events
(direction −1), restarting after each mode switch; the right-hand side, the event
functions and the resets are the model's hooks (through their array forms,
:mod:`flexarm.plant._advance`), the same ones the compiled loop runs. It is slow (one
``solve_ivp`` call per sample and per event) and exists to validate the compiled path.

Its event rule is the kernel's: an event fires when its function goes from > 0 to ≤ 0;
a step that starts exactly on a switching surface (g = 0, e.g. right after a stop) fires
only if g then goes below zero inside the step — never again at its start; one that
starts already below zero (past the model's tolerance) fires at once.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..plant.model import compiled, model_of


class CheckingIntegrator:
    """``advance`` with the signature of the compiled one, backed by ``solve_ivp``."""

    def __init__(self, p: np.ndarray, rtol: float = 1e-11, atol: float = 1e-13,
                 method: str = "DOP853"):
        self.plant = compiled(p)
        self.model = model_of(p)
        self.rtol = rtol
        self.atol = atol
        self.method = method

    def _goes_below(self, x, i, t, t_end, fun, plant, mode, u, p) -> bool:
        """Whether event i, sitting exactly on zero at t, goes below zero just after it (a
        crossing: fire, as the kernel does) or not (it stays on or above the surface: a
        reset that left g = 0 must not fire again at t)."""
        h = min(1e-9, 1e-6 * (t_end - t))
        probe = solve_ivp(fun, (t, t + h), x.copy(), method=self.method, rtol=self.rtol,
                          atol=self.atol)
        g = np.zeros(self.model.NEV)
        plant.event_values(probe.y[:, -1], mode, u, p, g)
        return bool(g[i] < 0.0)

    def advance(self, x, mode, u, p, t0, dt, nsub, ev_t, ev_code, ev_x, n_ev, max_ev):
        plant = self.plant
        nev = self.model.NEV
        tol = self.model.EVENT_TOL
        t_end = t0 + dt
        t = t0
        count = 0
        gbuf = np.zeros(nev)
        dx = np.zeros(x.shape[0])

        def fun(_t, y):
            plant.rhs(y, mode, u, p, dx)
            return dx.copy()

        def make_event(i):
            def ev(_t, y):
                plant.event_values(y, mode, u, p, gbuf)
                return gbuf[i]

            ev.terminal = True
            ev.direction = -1
            return ev

        while t < t_end:
            g0 = np.zeros(nev)
            plant.event_values(x, mode, u, p, g0)
            late = [i for i in range(nev) if g0[i] < -tol[i]]
            if late:  # already past zero at the start (beyond tolerance): apply at once
                te, i = t, late[0]
            else:
                # events sitting on zero at the start watch for a crossing below zero only
                events = [make_event(i) for i in range(nev)]
                sol = solve_ivp(fun, (t, t_end), x.copy(), method=self.method,
                                rtol=self.rtol, atol=self.atol, events=events)
                if sol.status == -1:
                    raise RuntimeError(f"solve_ivp failed at t = {t!r}: {sol.message}")
                fired = [(te[0], i) for i, te in enumerate(sol.t_events)
                         if te.size and not (te[0] == t and g0[i] == 0.0
                                             and not self._goes_below(x, i, t, t_end, fun,
                                                                      plant, mode, u, p))]
                if sol.status != 1 or not fired:
                    x[:] = sol.y[:, -1]
                    t = t_end
                    continue
                te, i = min(fired)
                x[:] = sol.y_events[i][0]
            plant.record_event_array(te, i, x, ev_t, ev_code, ev_x, n_ev)
            plant.apply_event(i, x, mode, u, p)
            count += 1
            if count > max_ev:
                return 1
            t = te
        return 0
