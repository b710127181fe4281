"""APIDSMC whose fictitious arm may not switch its contact mode at all (the package allows
64 switches per sample): composed, step and lane form alike, from the same pieces as
:func:`flexarm.control.apidsmc.apidsmc_step`, so that the chattering-arm failure of Block
III (the controller returns NaN, the run diverges) is reached in a short run."""

from typing import ClassVar

import numpy as np
from numba import njit

from flexarm.control.apidsmc import (
    APIDSMC,
    C_T,
    NF,
    NP,
    S_F,
    S_THM_PREV,
    block3_begin,
    lanes_begin,
    lanes_end,
    lanes_events,
    step_after_arm,
    step_start,
)
from flexarm.control.base import LaneForm
from flexarm.estimation.fictitious_arm import fict_start, fict_store
from flexarm.plant.layout import Y_THM
from flexarm.plant import _advance

MAX_SWITCHES = 0


@njit(cache=True)
def strict_arm_step(k, t, y, cp, cs, out):
    step_start(y, cp, cs)
    T = cp[C_T]
    C3, nsub = block3_begin(T, cp[:NP], cs)
    if k > 0:
        f = cs[S_F:S_F + NF]
        x, contact, n_ev = fict_start(f, cs[S_THM_PREV], y[Y_THM], T)
        none = f[0:0]
        x, contact, slip, aux, rc = _advance.advance_c(x, contact, 1, C3, 0.0, T, nsub, none,
                                                       none, none, n_ev, MAX_SWITCHES)
        fict_store(f, x, contact)
        if rc:
            return np.nan
    return step_after_arm(k, t, y, cp, cs, out, C3)


strict_arm_step_lanes = LaneForm(advance=_advance, begin=lanes_begin, events=lanes_events,
                                 end=lanes_end, max_events=MAX_SWITCHES)


class StrictArmAPIDSMC(APIDSMC):
    step_function: ClassVar = strict_arm_step
