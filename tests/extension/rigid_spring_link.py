"""A link model written outside flexarm: a rigid link on a spring–damper surface.

It lives in the tests only (no flexarm file names it) and is registered by entry point
(group ``flexarm.link_models``, name ``ext-rigid-spring``), to show that a link model is a
module of one's own. It reuses the lumped link's parameters (:class:`flexarm.params.PlantParams`):

* the link is rigid: tip, contact point and motor share one angle θ (``link.stiffness`` and
  the damping are not used);
* the rotor, gear and tip mass turn as one body, load-side inertia I = J n² + m l² [kg m²];
* the surface is the paper's spring–damper touched at λl:
  F_e = k_e λl (θ − θe) + v_e λl θ̇ in contact (eq. 4), acting on the arm with the torque λl F_e;
* the motor of eq. (18) without Coulomb friction (a plant with Γ_c > 0 is refused):
  I θ̈ = K n u − v n² θ̇ − λl F_e;
* the coupling torque measured is Γ_l = λl F_e (see :func:`link`).

State (θ, θ̇, s): s = θs − θe is the surface deflection (follows θ − θe in contact, relaxes
as ṡ = −(k_e/v_e) s after separation, as the lumped model's). Events: contact (gap
θe + s − θ), separation (F_e, unilateral contact); the motor never sticks. Only public
flexarm names are used.
"""

import numpy as np

from flexarm.errors import ParameterError
from flexarm.plant.layout import (
    EV_CONTACT,
    EV_SEPARATION,
    MODE_CONTACT,
    MODE_SLIP,
    NP,
    P_BILATERAL,
    P_GC,
    P_J,
    P_K,
    P_KE,
    P_KIND,
    P_L,
    P_LAM,
    P_M,
    P_N,
    P_THE,
    P_V,
    P_VE,
    fill_common_slots,
)
from flexarm.plant import lumped
from flexarm.plant.lumped import write_measurement
from flexarm.plant.model import hook

NAME = "ext-rigid-spring"
#: its code in the plant vector's kind slot (codes below 100 are flexarm's)
KIND = 4711
NX = 3
#: the common event table (contact and separation fire here; stop and breakaway never)
EVENTS, EVENT_TOL, NEV = lumped.EVENTS, lumped.EVENT_TOL, lumped.NEV

# the interval constants C
C_I, C_DRIVE, C_DAMP, C_KEL, C_VEL, C_LL, C_THE, C_RELAX, C_BILATERAL = range(9)


@hook
def consts(p, u):
    n = p[P_N]
    l = p[P_L]
    ll = p[P_LAM] * l
    ml2 = p[P_M] * l * l
    return (p[P_J] * n * n + ml2, p[P_K] * n * u, p[P_V] * n * n, p[P_KE] * ll, p[P_VE] * ll,
            ll, p[P_THE], p[P_KE] / p[P_VE], p[P_BILATERAL])


@hook
def link(x, contact, C):
    """(θ̈, θ̇c, F_e, Γ_l) with Γ_l = λl F_e, the surface's torque on the arm.

    The root torque of a rigid link would also carry the tip mass's m l² θ̈, which jumps
    with the input; the interface wants every output a function of the state and mode
    (a measurement is taken at the sample instant, as the input jumps), so it is left out.
    """
    fe = 0.0
    if contact:
        fe = C[C_KEL] * (x[0] - C[C_THE]) + C[C_VEL] * x[1]
    dd = (C[C_DRIVE] - C[C_DAMP] * x[1] - C[C_LL] * fe) / C[C_I]
    return dd, x[1], fe, C[C_LL] * fe


@hook
def deriv(x, contact, slip, C, aux):
    ds = x[1] if contact else -C[C_RELAX] * x[2]
    return x[1], aux[0], ds


@hook
def events(x, contact, slip, C, aux):
    g0 = 1.0
    g1 = 1.0
    if contact == 0:
        g0 = C[C_THE] + x[2] - x[0]
    elif C[C_BILATERAL] == 0.0:
        g1 = aux[2]
    return g0, g1, 1.0, 1.0


@hook
def reset(ev, x, contact, slip, C):
    if ev == EV_CONTACT:
        contact = 1
    elif ev == EV_SEPARATION:
        contact = 0
    return (x[0], x[1], x[0] - C[C_THE]), contact, slip


@hook
def input_jump(x, contact, slip, C, aux):
    return slip


@hook
def measure(x, contact, slip, C, aux, y):
    write_measurement(y, x[0], x[1], x[0], x[1], x[0], x[1], aux[2], aux[3], contact, slip)


@hook
def initial_mode(x, p, mode):
    mode[MODE_CONTACT] = 0
    mode[MODE_SLIP] = 1
    if x[0] >= p[P_THE] + x[2]:
        mode[MODE_CONTACT] = 1
        x[2] = x[0] - p[P_THE]


def plant_array(plant) -> np.ndarray:
    p = np.zeros(NP)
    p[P_KIND] = KIND
    fill_common_slots(p, plant)
    if p[P_GC] != 0.0:
        raise ParameterError(f"friction.coulomb_torque = {p[P_GC]!r}: the {NAME} link model "
                             "has no Coulomb friction (valid: 0)")
    return p


def with_derived(p: np.ndarray) -> np.ndarray:
    return p


def initial_state(p: np.ndarray, initial) -> np.ndarray:
    for name in ("angle", "rate"):
        tip, motor = getattr(initial, f"tip_{name}"), getattr(initial, f"motor_{name}")
        if tip != motor:
            raise ParameterError(f"initial.tip_{name} = {tip!r}: the {NAME} link is rigid, "
                                 f"its tip moves with the motor (valid: initial.motor_{name} "
                                 f"= {motor!r})")
    return np.array([initial.motor_angle, initial.motor_rate, 0.0])


def state_size(p: np.ndarray) -> int:
    return NX


def state_names(p: np.ndarray) -> tuple[str, ...]:
    return ("θ", "θ̇", "s")
