"""The registry of controllers that run inside the compiled kernel.

The kernel dispatches on an integer kind (:mod:`flexarm.control.kinds`); each
kind is one module's ``step``. A user's own idea runs without recompiling the
package through the Python loop (see :mod:`flexarm.control.base`).
"""

from __future__ import annotations

from .._jit import njit
from .apidsmc import apidsmc_step
from .basic import hold_step, pd_step, tick_step
from .kinds import CTRL_APIDSMC, CTRL_PD, CTRL_TICK


@njit(cache=True, inline="always")
def controller_step(kind, k, t, y, cp, cs, out):
    if kind == CTRL_APIDSMC:
        return apidsmc_step(k, t, y, cp, cs, out)
    if kind == CTRL_PD:
        return pd_step(k, t, y, cp, cs, out)
    if kind == CTRL_TICK:
        return tick_step(k, t, y, cp, cs, out)
    return hold_step(k, t, y, cp, cs, out)
