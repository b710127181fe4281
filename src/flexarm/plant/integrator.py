"""The integrator test plant ẋ = u (θm = ∫u): the engine's sampling and hold tests.

It has the lumped layout's six slots (θm = x[0] integrates the input, the rest stay
zero), no link, no contact and no friction events; the motor always "slips".
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from .layout import (
    MODE_CONTACT,
    MODE_SLIP,
    PLANT_INTEGRATOR,
    Y_CONTACT,
    Y_DTHC,
    Y_DTHM,
    Y_DTHT,
    Y_FE,
    Y_GL,
    Y_SLIP,
    Y_THC,
    Y_THM,
    Y_THT,
)

NAME = "integrator"
KIND = PLANT_INTEGRATOR
NX = 6
EVENTS = (("contact", 1e-10), ("separation", 1e-9), ("stop", 1e-10), ("breakaway", 1e-9))
EVENT_TOL = (1e-10, 1e-9, 1e-10, 1e-9)
NEV = 4


@njit(cache=True, inline="always")
def consts(p, u):
    return (u,)


@njit(cache=True, inline="always")
def link(x, contact, C):
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def deriv(x, contact, slip, C, aux):
    return C[0], 0.0, 0.0, 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def events(x, contact, slip, C, aux):
    return 1.0, 1.0, 1.0, 1.0


@njit(cache=True, inline="always")
def reset(ev, x, contact, slip, C):
    return x, contact, slip


@njit(cache=True, inline="always")
def input_jump(x, contact, slip, C, aux):
    return slip


@njit(cache=True, inline="always")
def measure(x, contact, slip, C, aux, y):
    y[Y_THM] = x[0]
    y[Y_DTHM] = x[1]
    y[Y_THT] = x[2]
    y[Y_DTHT] = x[3]
    y[Y_THC] = x[4]
    y[Y_DTHC] = 0.0
    y[Y_FE] = 0.0
    y[Y_GL] = 0.0
    y[Y_CONTACT] = contact
    y[Y_SLIP] = slip


@njit(cache=True)
def initial_mode(x, p, mode):
    mode[MODE_CONTACT] = 0
    mode[MODE_SLIP] = 1


def with_derived(p: np.ndarray) -> np.ndarray:
    return p


def initial_state(p: np.ndarray, initial) -> np.ndarray:
    x = np.zeros(NX)
    x[0] = initial.motor_angle
    return x


def state_size(p: np.ndarray) -> int:
    return NX


def state_names(p: np.ndarray) -> tuple[str, ...]:
    return ("x", "x1", "x2", "x3", "x4", "x5")
