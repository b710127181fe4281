"""One interface over the plant kinds, for the integrators and the kernel.

Every function dispatches on ``p[P_KIND]`` to the model module of that kind
(:mod:`flexarm.plant.lumped`; the integrator test plant ẋ = u lives in the
lumped module's functions; :mod:`flexarm.plant.beam_plant` for the distributed beam).
The state size depends on the kind (:func:`state_size`); the measurement vector y
(layout ``Y_*``) is common.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from . import beam_plant, lumped
from .layout import (
    MODE_CONTACT,
    MODE_SLIP,
    NX,
    P_GC,
    P_KIND,
    PLANT_BEAM,
    PLANT_INTEGRATOR,
    X_DTHM,
    X_DTHT,
    X_THC,
    X_THM,
    X_THT,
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


@njit(cache=True)
def state_size(p):
    if p[P_KIND] == PLANT_BEAM:
        return beam_plant.state_size(p)
    return NX


def plant_vector(plant) -> np.ndarray:
    """Kernel parameter vector of validated :class:`~flexarm.params.PlantParams`, any link model."""
    if plant.link_model == "beam":
        return beam_plant.plant_array(plant)
    return lumped.plant_array(plant)


def with_derived(p: np.ndarray) -> np.ndarray:
    """A copy of plant vector p with its derived slots recomputed from the primary ones.

    Use after editing a primary slot by hand (e.g. ``p[P_LAM]``): the kernel reads the
    derived slots (M⁻¹ of eq. 13) and never recomputes them itself.
    """
    q = np.array(p, dtype=float, copy=True)
    if q.ndim != 1 or not np.all(np.isfinite(q)):
        from ..errors import ParameterError
        raise ParameterError(f"plant_vector must be a finite 1-D vector; got {p!r}")
    if q.size and q[P_KIND] == PLANT_BEAM:
        return beam_plant.with_derived(q)
    return lumped.with_derived(q)


def initial_state(p: np.ndarray, initial) -> np.ndarray:
    """State vector of an :class:`~flexarm.params.InitialState` for plant vector p (rigid-body
    angles and rates of the motor and tip; the link starts undeflected beyond that)."""
    if p[P_KIND] == PLANT_BEAM:
        return beam_plant.initial_state(p, initial)
    x = np.zeros(state_size(p))
    x[X_THM] = initial.motor_angle
    x[X_DTHM] = initial.motor_rate
    x[X_THT] = initial.tip_angle
    x[X_DTHT] = initial.tip_rate
    return x


def fastest_rate(p: np.ndarray) -> float:
    """|fastest eigenvalue| of the plant linearised at rest, free and in contact [1/s]."""
    if p[P_KIND] == PLANT_INTEGRATOR:
        return 0.0
    n = state_size(p)
    rate = 0.0
    for contact in (0, 1):
        mode = np.array([contact, 1], dtype=np.int64)
        x = np.zeros(n)
        f0 = np.zeros(n)
        rhs(x, mode, 0.0, p, f0)
        a = np.zeros((n, n))
        for j in range(n):
            xj = x.copy()
            xj[j] += 1e-7
            fj = np.zeros(n)
            rhs(xj, mode, 0.0, p, fj)
            a[:, j] = (fj - f0) / 1e-7
        rate = max(rate, float(np.max(np.abs(np.linalg.eigvals(a)))))
    return rate


@njit(cache=True)
def rhs(x, mode, u, p, dx):
    if p[P_KIND] == PLANT_BEAM:
        beam_plant.rhs(x, mode, u, p, dx)
        return
    lumped.rhs(x, mode, u, p, dx)


@njit(cache=True)
def event_values(x, mode, u, p, g):
    if p[P_KIND] == PLANT_BEAM:
        beam_plant.event_values(x, mode, u, p, g)
        return
    lumped.event_values(x, mode, u, p, g)


@njit(cache=True)
def apply_event(ev, x, mode, u, p):
    if p[P_KIND] == PLANT_BEAM:
        beam_plant.apply_event(ev, x, mode, u, p)
        return
    lumped.apply_event(ev, x, mode, u, p)


@njit(cache=True, inline="always")
def update_mode_for_input(x, mode, u, p):
    """At a sample instant the held input jumps: a stuck motor may break away.

    Returns True when the stick/slip mode changed. The stick law is the plant's
    (:func:`flexarm.plant.lumped.slip_direction`); only the load torque depends on the model.
    """
    if p[P_KIND] == PLANT_INTEGRATOR or mode[MODE_SLIP] != 0:
        return False
    if p[P_GC] == 0.0:
        mode[MODE_SLIP] = 1  # no friction: the sign is irrelevant, never stuck
        return True
    if p[P_KIND] == PLANT_BEAM:
        gl = beam_plant.stuck_load_torque(x, mode[MODE_CONTACT], p)
    else:
        gl = lumped.stuck_load_torque(x, mode[MODE_CONTACT], p)
    slip = lumped.slip_direction(u, gl, p)
    if slip != 0:
        mode[MODE_SLIP] = slip
        return True
    return False

@njit(cache=True)
def initial_mode(x, p, mode):
    if p[P_KIND] == PLANT_BEAM:
        beam_plant.initial_mode(x, p, mode)
        return
    lumped.initial_mode(x, p, mode)


@njit(cache=True, inline="always")
def outputs(x, mode, p, y):
    """True plant signals (θm, θ̇m, θt, θ̇t, θc, θ̇c, F_e, Γ_l, contact, slip) into y."""
    if p[P_KIND] == PLANT_BEAM:
        beam_plant.outputs(x, mode, p, y)
        return
    y[Y_THM] = x[X_THM]
    y[Y_DTHM] = x[X_DTHM]
    y[Y_THT] = x[X_THT]
    y[Y_DTHT] = x[X_DTHT]
    y[Y_THC] = x[X_THC]
    if p[P_KIND] == PLANT_INTEGRATOR:
        y[Y_DTHC] = 0.0
        y[Y_FE] = 0.0
        y[Y_GL] = 0.0
    else:
        ddtht, dthc, fe, gl = lumped.link_outputs(x, mode[MODE_CONTACT], p)
        y[Y_DTHC] = dthc
        y[Y_FE] = fe
        y[Y_GL] = gl
    y[Y_CONTACT] = mode[MODE_CONTACT]
    y[Y_SLIP] = mode[MODE_SLIP]
