"""The integrator test plant ẋ = u (θm = ∫u): the engine's sampling and hold tests.

It has the lumped layout's six slots (θm = x[0] integrates the input, the rest stay
zero), no link, no contact and no friction events; the motor always "slips".
"""

from __future__ import annotations

import numpy as np

from .._jit import INLINE_IN_LANES, njit
from . import lumped
from .layout import MODE_CONTACT, MODE_SLIP, NP, P_KIND, PLANT_INTEGRATOR, fill_common_slots

NAME = "integrator"
KIND = PLANT_INTEGRATOR
NX = 6
#: the common event table (none of them ever fires here)
EVENTS, EVENT_TOL, NEV = lumped.EVENTS, lumped.EVENT_TOL, lumped.NEV


@njit(cache=True, inline=INLINE_IN_LANES)
def consts(p, u):
    return (u,)


@njit(cache=True, inline=INLINE_IN_LANES)
def link(x, contact, C):
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True, inline=INLINE_IN_LANES)
def deriv(x, contact, slip, C, aux):
    return C[0], 0.0, 0.0, 0.0, 0.0, 0.0


@njit(cache=True, inline=INLINE_IN_LANES)
def events(x, contact, slip, C, aux):
    return 1.0, 1.0, 1.0, 1.0


@njit(cache=True, inline=INLINE_IN_LANES)
def reset(ev, x, contact, slip, C):
    return x, contact, slip


@njit(cache=True, inline=INLINE_IN_LANES)
def input_jump(x, contact, slip, C, aux):
    return slip


@njit(cache=True, inline=INLINE_IN_LANES)
def measure(x, contact, slip, C, aux, y):
    """The lumped model's measurement with no link: θ̇c, F_e and Γ_l are zero (aux)."""
    lumped.measure(x, contact, slip, C, aux, y)


@njit(cache=True)
def initial_mode(x, p, mode):
    mode[MODE_CONTACT] = 0
    mode[MODE_SLIP] = 1


def plant_array(plant) -> np.ndarray:
    """The kernel vector of a PlantParams: the common slots and this model's kind (nothing
    reads them: ẋ = u)."""
    p = np.zeros(NP)
    p[P_KIND] = KIND
    fill_common_slots(p, plant)
    return p


def with_derived(p: np.ndarray) -> np.ndarray:
    return p


#: the lumped layout's six slots (the link slots stay as given: nothing moves them)
initial_state, state_size = lumped.initial_state, lumped.state_size


def state_names(p: np.ndarray) -> tuple[str, ...]:
    return ("x", "x1", "x2", "x3", "x4", "x5")
