"""The registry of controllers that run inside the compiled kernel.

The kernel dispatches on an integer kind; each kind is one module's ``step``.
A user's own idea runs without recompiling the package through the Python
loop (:class:`flexarm.control.base.PythonController`).
"""

from __future__ import annotations

from numba import njit

from .basic import hold_step, pd_step, tick_step

CTRL_HOLD = 0
CTRL_TICK = 1
CTRL_PD = 2
CTRL_APIDSMC = 3


@njit(cache=True)
def controller_step(kind, k, t, y, cp, cs, out):
    if kind == CTRL_PD:
        return pd_step(k, t, y, cp, cs, out)
    if kind == CTRL_TICK:
        return tick_step(k, t, y, cp, cs, out)
    return hold_step(k, t, y, cp, cs, out)
