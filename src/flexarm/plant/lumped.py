"""Lumped-mass flexible link with actuator, friction and environment (Block I).

The model is written once, here, in the form the integrators run: compiled functions of
the state as a tuple of scalars, the contact/slip mode and the per-interval constants
``C`` (:func:`consts`, the parameter products with the held input). They are the hooks
of :mod:`flexarm.plant.model`'s link-model interface:

==================  =========================================================================
hook                what
==================  =========================================================================
``consts(p, u)``    the constants of one hold interval (parameter products, K n u)
``link(x, c, C)``   link outputs (θ̈t, θ̇c, F_e, Γ_l) of eqs. (4), (5), (12)–(14)
``deriv``           ẋ from the state and the link outputs (eq. 18 for the motor)
``events``          event functions (one per :data:`EVENTS` entry)
``reset``           the state and mode after an event
``input_jump``      the slip mode at a sample instant, when the held input jumps
``measure``         the measurement vector y (``layout.Y_*``)
==================  =========================================================================

The array-form functions below (:func:`link_outputs`, :func:`motor_accel`,
:func:`link_contact`) and those of :mod:`flexarm.plant._advance` (``rhs``, ``event_values``,
``apply_event``, for any model; :mod:`flexarm.plant.model` routes to them) call these
same hooks: the kernel, the Python loop, the batch, the checking path and Block III's
fictitious arm all run one definition.

State ``x`` (see :mod:`flexarm.plant.layout`)

=====  ========  ==========  ====================================================
slot   symbol    unit        meaning
=====  ========  ==========  ====================================================
0      θm        rad         motor angle at the gear output (load side)
1      θ̇m        rad/s       motor rate
2      θt        rad         tip (payload) angle
3      θ̇t        rad/s       tip rate
4      θc        rad         angle of the point λl (state in contact; free shape
                             θm + λ(3−λ)/2·(θt−θm) in free motion)
5      θs − θe   rad         surface deflection (follows θc in contact, relaxes
                             with time constant v_e/k_e after separation)
=====  ========  ==========  ====================================================

Mode ``(contact, slip)``: contact ∈ {0, 1}; slip ∈ {0 (stuck), +1, −1}.
Input ``u``: the *applied* (already saturated) servo-amplifier voltage [V].
Signs: angles grow towards the surface; F_e > 0 presses on it.
"""

from __future__ import annotations

import numpy as np

from .._jit import INLINE_IN_LANES, njit
from .._scalar import min2
from .layout import NP, fill_common_slots
from .layout import (
    EV_BREAKAWAY,
    EV_CONTACT,
    EV_SEPARATION,
    EV_STOP,
    MODE_CONTACT,
    MODE_SLIP,
    P_BILATERAL,
    P_C,
    P_GC,
    P_J,
    P_K,
    P_KE,
    P_L,
    P_LAM,
    P_M,
    P_MI11,
    P_MI12,
    P_MI21,
    P_MI22,
    P_N,
    P_STICK_LAW,
    P_TAU,
    P_THE,
    P_V,
    P_VE,
    PLANT_LUMPED,
    X_DTHM,
    X_S,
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

NAME = "lumped"
KIND = PLANT_LUMPED
#: state slots (θm, θ̇m, θt, θ̇t, θc, s)
NX = 6
#: events (name, tolerance): an event fires when its function goes from > 0 to ≤ 0
#: (direction −1, as SciPy's ``solve_ivp`` events); the tolerance is how far past zero it
#: may be seen without a bracket before it is applied late: gap [rad], force [N], motor
#: rate [rad/s], torque [N·m]. The index is the event code (layout ``EV_*``).
EVENTS = (("contact", 1e-10), ("separation", 1e-9), ("stop", 1e-10), ("breakaway", 1e-9))
EVENT_TOL = (1e-10, 1e-9, 1e-10, 1e-9)
NEV = 4

# ---- the constants tuple C (indices)
C_ML2 = 0  # m l²
C_C = 1  # c
C_TAU = 2  # τ
C_K2 = 3  # 2c/l
C_K2TAU = 4  # (2c/l) τ
C_KEL3 = 5  # k_e λ³ l
C_3ML = 6  # 3 − λ
C_KELL = 7  # k_e λ l
C_VELL = 8  # v_e λ l
C_LL = 9  # λ l
C_THE = 10  # θe
C_I11, C_I12, C_I21, C_I22 = 11, 12, 13, 14  # M⁻¹ of eq. (13)
C_SHAPE = 15  # λ(3 − λ)/2, free-shape factor
C_KE = 16  # k_e
C_VE = 17  # v_e
C_DRIVE = 18  # K n u
C_VN2 = 19  # v n²
C_GC = 20  # Γ_c (0 when the motor is kinematic)
C_JN2 = 21  # J n²
C_BILATERAL = 22  # 1 = bilateral contact
C_STICK_LAW = 23  # 0 Karnopp, 1 eq. (19) literal
C_KINEMATIC = 24  # 1: θm driven at the constant rate x[1] (Block III's fictitious arm)


# --------------------------------------------------------------------------- constants
@njit(cache=True, inline=INLINE_IN_LANES, entry=True)  # from Python too
def contact_matrix_inverse(m, l, c, tau, ve, lam):
    """M⁻¹ of eq. (13) (with the Kelvin–Voigt term), entries (i11, i12, i21, i22).

    det M = m l² v_e λ³ (λ−1)²(λ−4) < 0 on (0, 1) when τ = 0.
    """
    l3 = lam * lam * lam * l
    m11 = m * l * lam * (3.0 - lam)
    m12 = 2.0 * ve * l3 + 2.0 * c / l * tau
    m21 = 2.0 * m * l
    m22 = (3.0 - lam) * ve * l3
    det = m11 * m22 - m12 * m21
    return m22 / det, -m12 / det, -m21 / det, m11 / det


@njit(cache=True, inline=INLINE_IN_LANES)
def consts_at(p, u, lam, i11, i12, i21, i22, kinematic):
    """The constants of one hold interval at contact ratio λ with M⁻¹ = (i11 … i22) given.

    ``kinematic``: the motor angle is driven at the constant rate x[1] (no motor dynamics,
    no friction events): Block III's fictitious arm, the same link driven by θm.
    """
    m = p[P_M]
    l = p[P_L]
    c = p[P_C]
    tau = p[P_TAU]
    ke = p[P_KE]
    n = p[P_N]
    l3 = lam * lam * lam * l
    k2 = 2.0 * c / l
    return (m * l * l, c, tau, k2, k2 * tau, ke * l3, 3.0 - lam, ke * lam * l,
            p[P_VE] * lam * l, lam * l, p[P_THE], i11, i12, i21, i22,
            0.5 * lam * (3.0 - lam), ke, p[P_VE],
            p[P_K] * n * u, p[P_V] * n * n, 0.0 if kinematic else p[P_GC], p[P_J] * n * n,
            p[P_BILATERAL], p[P_STICK_LAW], 1.0 if kinematic else 0.0)


@njit(cache=True, inline=INLINE_IN_LANES)
def consts(p, u):
    """Hook: the constants of a hold interval with input u (the plant's own λ and M⁻¹)."""
    return consts_at(p, u, p[P_LAM], p[P_MI11], p[P_MI12], p[P_MI21], p[P_MI22], np.bool_(False))


# --------------------------------------------------------------------------- the model
@njit(cache=True, inline=INLINE_IN_LANES)
def link(x, contact, C):
    """Hook: (θ̈t, θ̇c, F_e, Γ_l) of the link in its contact mode.

    Contact at λl, eqs. (9), (11)–(13) solved as M·(θ̈t, θ̇c) = N, with F_e of eq. (4) (on
    the environment) and Γ_l = m l² θ̈t + λl F_e of eq. (5); Kelvin–Voigt damping replaces
    every beam deflection δ by δ + τ δ̇ (adds (2c/l)τ to M₁₂ and (2c/l)τ θ̇m to N₁).
    Free motion, eq. (14): m l² θ̈t = Γ_l = c(θm − θt) (+ τ-damping); θc is the static
    shape, or with τ > 0 relaxes to it as z + τż = 0 (eqs. 9, 11 at F_e = 0).
    """
    thm = x[0]
    dthm = x[1]
    tht = x[2]
    dtht = x[3]
    thc = x[4]
    if contact:
        dc = C[C_KEL3] * (thc - C[C_THE])
        n1 = C[C_K2] * (thm - thc) + C[C_K2TAU] * dthm - 2.0 * dc
        n2 = C[C_K2] * ((thm - tht) + C[C_TAU] * (dthm - dtht)) - C[C_3ML] * dc
        ddtht = C[C_I11] * n1 + C[C_I12] * n2
        dthc = C[C_I21] * n1 + C[C_I22] * n2
        fe = C[C_KELL] * (thc - C[C_THE]) + C[C_VELL] * dthc  # eq. (4)
        gl = C[C_ML2] * ddtht + C[C_LL] * fe  # eq. (5)
        return ddtht, dthc, fe, gl
    tau = C[C_TAU]
    gl = C[C_C] * ((thm - tht) + tau * (dthm - dtht))  # eq. (14)
    ddtht = gl / C[C_ML2]
    dthc = dthm + C[C_SHAPE] * (dtht - dthm)
    if tau > 0.0:
        dthc = dthc - (thc - (thm + C[C_SHAPE] * (tht - thm))) / tau
    return ddtht, dthc, 0.0, gl


@njit(cache=True, inline=INLINE_IN_LANES)
def motor_accel_c(dthm, gl, slip, C):
    """θ̈m from eq. (18): J n² θ̈m = K n u − v n² θ̇m − Γ_c·slip − Γ_l (0 while stuck)."""
    if slip == 0 or C[C_KINEMATIC] != 0.0:
        return 0.0
    return (C[C_DRIVE] - C[C_VN2] * dthm - C[C_GC] * slip - gl) / C[C_JN2]


@njit(cache=True, inline=INLINE_IN_LANES)
def deriv(x, contact, slip, C, aux):
    """Hook: ẋ from the state and the link outputs ``aux`` = :func:`link` (x, contact, C)."""
    ddtht, dthc, fe, gl = aux
    dthm = x[1]
    d0 = dthm if slip != 0 else 0.0
    d1 = motor_accel_c(dthm, gl, slip, C)
    if contact:
        d5 = dthc
    else:
        d5 = -x[5] * C[C_KE] / C[C_VE]  # massless surface relaxing to θe
    return d0, d1, x[3], ddtht, dthc, d5


@njit(cache=True, inline=INLINE_IN_LANES)
def _sign(v):
    return 1 if v >= 0.0 else -1


@njit(cache=True, inline=INLINE_IN_LANES)
def stick_margin_c(drive, gl, law):
    """Torque the friction must hold for the motor to stay stuck (load side) [N·m], ≥ 0.

    Karnopp: |K n u − Γ_l|. Eq. (19) literal variant (law 1): the paper's test on |K n u|
    alone, and, as no law can start the motor against its net torque, also |K n u − Γ_l|:
    the motor breaks away only when both exceed Γ_c (spec §2, friction).
    """
    net = abs(drive - gl)
    if law == 1.0:
        return min2(abs(drive), net)
    return net


@njit(cache=True, inline=INLINE_IN_LANES)
def stuck_slip(drive, gl, gc, law):
    """Mode a motor at rest takes: 0 (stuck) or the sign of its net torque K n u − Γ_l."""
    if stick_margin_c(drive, gl, law) <= gc:
        return 0
    return _sign(drive - gl)


@njit(cache=True, inline=INLINE_IN_LANES)
def events(x, contact, slip, C, aux):
    """Hook: the event functions (fire on > 0 → ≤ 0; inactive ones hold +1).

    contact: gap θe + s − θc (free); separation: F_e (unilateral contact); stop: slip·θ̇m
    (slipping motor); breakaway: Γ_c − stick margin (stuck motor).
    """
    fe = aux[2]
    gl = aux[3]
    g0 = 1.0
    g1 = 1.0
    g2 = 1.0
    g3 = 1.0
    if contact == 0:
        g0 = C[C_THE] + x[5] - x[4]
    elif C[C_BILATERAL] == 0.0:
        g1 = fe
    if C[C_GC] > 0.0:
        if slip != 0:
            g2 = slip * x[1]
        else:
            g3 = C[C_GC] - stick_margin_c(C[C_DRIVE], gl, C[C_STICK_LAW])
    return g0, g1, g2, g3


@njit(cache=True, inline=INLINE_IN_LANES)
def reset(ev, x, contact, slip, C):
    """Hook: (x, contact, slip) after event ``ev``; θm, θt and θc stay continuous."""
    x0, x1, x2, x3, x4, x5 = x
    if ev == EV_CONTACT:
        contact = 1
        x5 = x4 - C[C_THE]
    elif ev == EV_SEPARATION:
        contact = 0
        if C[C_TAU] == 0.0:  # F_e = 0 puts θc on the static shape (up to round-off)
            x4 = x0 + C[C_SHAPE] * (x2 - x0)
        x5 = x4 - C[C_THE]  # the surface starts relaxing from the contact point
    elif ev == EV_STOP:
        x1 = 0.0
        gl = link((x0, x1, x2, x3, x4, x5), contact, C)[3]
        slip = stuck_slip(C[C_DRIVE], gl, C[C_GC], C[C_STICK_LAW])
    elif ev == EV_BREAKAWAY:
        gl = link(x, contact, C)[3]
        # at the crossing the margin equals Γ_c; the net torque gives the direction
        slip = _sign(C[C_DRIVE] - gl)
    return (x0, x1, x2, x3, x4, x5), contact, slip


@njit(cache=True, inline=INLINE_IN_LANES)
def input_jump(x, contact, slip, C, aux):
    """Hook: the slip mode at a sample instant, the new input held (a stuck motor may break
    away); without friction the motor is never stuck."""
    if slip != 0 or C[C_KINEMATIC] != 0.0:
        return slip
    if C[C_GC] == 0.0:
        return 1
    return stuck_slip(C[C_DRIVE], aux[3], C[C_GC], C[C_STICK_LAW])


@njit(cache=True, inline=INLINE_IN_LANES)
def write_measurement(y, thm, dthm, tht, dtht, thc, dthc, fe, gl, contact, slip):
    """The measurement vector y (layout ``Y_*``), for every link model."""
    y[Y_THM] = thm
    y[Y_DTHM] = dthm
    y[Y_THT] = tht
    y[Y_DTHT] = dtht
    y[Y_THC] = thc
    y[Y_DTHC] = dthc
    y[Y_FE] = fe
    y[Y_GL] = gl
    y[Y_CONTACT] = contact
    y[Y_SLIP] = slip


@njit(cache=True, inline=INLINE_IN_LANES)
def measure(x, contact, slip, C, aux, y):
    """Hook: the true plant signals (θm, θ̇m, θt, θ̇t, θc, θ̇c, F_e, Γ_l, contact, slip)."""
    write_measurement(y, x[0], x[1], x[2], x[3], x[4], aux[1], aux[2], aux[3], contact, slip)


@njit(cache=True)
def initial_mode(x, p, mode):
    """Mode of an initial state (array): in contact if the free shape already touches."""
    mode[MODE_CONTACT] = 0
    mode[MODE_SLIP] = 0
    x[X_THC] = free_shape_angle(x[X_THM], x[X_THT], p[P_LAM])
    if x[X_THC] >= p[P_THE] + x[X_S]:
        mode[MODE_CONTACT] = 1
        x[X_S] = x[X_THC] - p[P_THE]
    if x[X_DTHM] != 0.0 or p[P_GC] == 0.0:
        mode[MODE_SLIP] = _sign(x[X_DTHM])


# ------------------------------------------------- array forms (wrappers of the hooks)
@njit(cache=True, inline=INLINE_IN_LANES)
def _tuple(x):
    return x[0], x[1], x[2], x[3], x[4], x[5]


@njit(cache=True, inline=INLINE_IN_LANES)
def free_shape_angle(thm, tht, lam):
    """θc of the unloaded point λl: θm + λ(3 − λ)/2 · (θt − θm) (static cantilever shape)."""
    return thm + 0.5 * lam * (3.0 - lam) * (tht - thm)


@njit(cache=True)
def link_outputs(x, contact, p):
    """(θ̈t, θ̇c, F_e, Γ_l) of the plant's link (array state) in its contact mode."""
    return link(_tuple(x), contact, consts(p, 0.0))


@njit(cache=True)
def link_contact(thm, dthm, tht, dtht, thc, m, l, c, tau, ke, ve, the, lam):
    """(θ̈t, θ̇c, F_e, Γ_l) in contact at λl for the given link and surface (:func:`link`)."""
    p = np.zeros(P_MI22 + 1)
    p[P_M], p[P_L], p[P_C], p[P_TAU], p[P_KE], p[P_VE], p[P_THE], p[P_N] = (
        m, l, c, tau, ke, ve, the, 1.0)
    i11, i12, i21, i22 = contact_matrix_inverse(m, l, c, tau, ve, lam)
    C = consts_at(p, 0.0, lam, i11, i12, i21, i22, np.bool_(False))
    return link((thm, dthm, tht, dtht, thc, 0.0), 1, C)


@njit(cache=True)
def motor_accel(u, dthm, gl, slip, p):
    """θ̈m of eq. (18) for input u (array-side form of :func:`motor_accel_c`)."""
    return motor_accel_c(dthm, gl, slip, consts(p, u))


@njit(cache=True)
def slip_direction(u, gl, p):
    """Mode a motor at rest takes under input u: 0 (stuck) or the sign of K n u − Γ_l."""
    return stuck_slip(p[P_K] * p[P_N] * u, gl, p[P_GC], p[P_STICK_LAW])


@njit(cache=True)
def stick_margin(u, gl, p):
    """:func:`stick_margin_c` for input u and plant vector p [N·m]."""
    return stick_margin_c(p[P_K] * p[P_N] * u, gl, p[P_STICK_LAW])


@njit(cache=True)
def stuck_load_torque(x, contact, p):
    """Γ_l the link puts on a stuck motor (the load side of the stick test)."""
    return link_outputs(x, contact, p)[3]


# --------------------------------------------------------------------------- diagnostics
@njit(cache=True)
def mechanical_energy(x, mode, p):
    """Kinetic + beam strain + surface spring energy [J] (dissipated by friction, v, v_e, τ).

    Written independently of :func:`link` (the cantilever's compliance matrix), so energy
    tests check the model rather than a copy of it.
    """
    n = p[P_N]
    m = p[P_M]
    l = p[P_L]
    lam = p[P_LAM]
    kin = 0.5 * p[P_J] * n * n * x[X_DTHM] ** 2 + 0.5 * m * l * l * x[3] ** 2
    # cantilever (EI = c l/3) loaded at λl and l: energy ½ yᵀ C⁻¹ y
    ei = p[P_C] * l / 3.0
    c11 = (lam * l) ** 3 / (3.0 * ei)
    c12 = (lam * l) ** 2 * (3.0 * l - lam * l) / (6.0 * ei)
    c22 = l**3 / (3.0 * ei)
    y1 = lam * l * (x[X_THC] - x[X_THM])
    y2 = l * (x[X_THT] - x[X_THM])
    det = c11 * c22 - c12 * c12
    strain = 0.5 * (c22 * y1 * y1 - 2.0 * c12 * y1 * y2 + c11 * y2 * y2) / det
    surface = 0.5 * p[P_KE] * (lam * l * x[X_S]) ** 2
    return kin + strain + surface


@njit(cache=True, entry=True)  # from Python too
def contact_stiff_rate(p, lam, i21, i22):
    """≈ |fastest eigenvalue| of contact at λl: |∂θ̇c/∂θc| of eq. (12) [1/s], from M⁻¹.

    Within 2 % of the true value for the paper's arm (−255 s⁻¹ at λ = 0.8,
    −1.7·10³ s⁻¹ at 0.95); used to choose the fictitious arm's sub-steps cheaply.
    """
    l3 = lam * lam * lam * p[P_L]
    k2 = 2.0 * p[P_C] / p[P_L]
    ke = p[P_KE]
    return abs(i21 * (-k2 - 2.0 * ke * l3) + i22 * (-(3.0 - lam) * ke * l3))


# --------------------------------------------------------------------------- Python side
def plant_array(plant) -> np.ndarray:
    """Flatten validated :class:`flexarm.params.PlantParams` into the kernel's vector."""
    p = np.zeros(NP)
    p[0] = PLANT_LUMPED
    fill_common_slots(p, plant)
    return with_derived(p)


def with_derived(p: np.ndarray) -> np.ndarray:
    """Fill the derived slots (M⁻¹ of eq. 13) of a plant vector from its primary ones."""
    p[P_MI11], p[P_MI12], p[P_MI21], p[P_MI22] = contact_matrix_inverse(
        p[P_M], p[P_L], p[P_C], p[P_TAU], p[P_VE], p[P_LAM])
    return p


def initial_state(p: np.ndarray, initial) -> np.ndarray:
    """State vector of an :class:`~flexarm.params.InitialState` (link undeflected)."""
    x = np.zeros(NX)
    x[X_THM] = initial.motor_angle
    x[X_DTHM] = initial.motor_rate
    x[X_THT] = initial.tip_angle
    x[3] = initial.tip_rate
    return x


def state_size(p: np.ndarray) -> int:
    return NX


def state_names(p: np.ndarray) -> tuple[str, ...]:
    return ("θm", "θ̇m", "θt", "θ̇t", "θc", "s")
