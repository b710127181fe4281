"""Lumped-mass flexible link with actuator, friction and environment (Block I).

Pure, compiled model functions of (state, mode, input, parameters); the fast
kernel and the SciPy checking path both call exactly these.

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

Mode ``mode = (contact, slip)``: contact ∈ {0, 1}; slip ∈ {0 (stuck), +1, −1}.
Input ``u``: the *applied* (already saturated) servo-amplifier voltage [V].
Signs: angles grow towards the surface; F_e > 0 presses on it.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from .layout import (
    EV_BREAKAWAY,
    EV_CONTACT,
    EV_SEPARATION,
    EV_STOP,
    MODE_CONTACT,
    MODE_SLIP,
    NEV,
    P_BILATERAL,
    P_C,
    P_GC,
    P_J,
    P_K,
    P_KE,
    P_KIND,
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
    PLANT_INTEGRATOR,
    X_DTHM,
    X_DTHT,
    X_S,
    X_THC,
    X_THM,
    X_THT,
)


@njit(cache=True, inline="always")
def free_shape_angle(thm, tht, lam):
    """θc of the unloaded point λl: θm + λ(3 − λ)/2 · (θt − θm) (static cantilever shape)."""
    return thm + 0.5 * lam * (3.0 - lam) * (tht - thm)


@njit(cache=True, inline="always")
def free_contact_rate(thm, dthm, tht, dtht, thc, lam, tau):
    """θ̇c of the unloaded point λl in free motion.

    Without beam damping θc is the static shape (z = 0, z = θc − shape). With
    Kelvin–Voigt damping eqs. (9), (11) at F_e = 0 give z + τ ż = 0: a deflection
    left at separation relaxes with time constant τ instead of vanishing at once.
    """
    shape_rate = dthm + 0.5 * lam * (3.0 - lam) * (dtht - dthm)
    if tau > 0.0:
        return shape_rate - (thc - free_shape_angle(thm, tht, lam)) / tau
    return shape_rate


@njit(cache=True, inline="always")
def link_free(thm, dthm, tht, dtht, m, l, c, tau):
    """Free motion, eq. (14): returns (θ̈t, Γ_l) with m l² θ̈t = Γ_l = c(θm − θt) (+ τ-damping)."""
    gl = c * ((thm - tht) + tau * (dthm - dtht))
    return gl / (m * l * l), gl


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def link_contact_minv(thm, dthm, tht, dtht, thc, m, l, c, tau, ke, ve, the, lam,
                      i11, i12, i21, i22):
    """:func:`link_contact` with M⁻¹ given (the hot path: no division)."""
    l3 = lam * lam * lam * l
    k2 = 2.0 * c / l
    dc = ke * l3 * (thc - the)
    n1 = k2 * (thm - thc) + k2 * tau * dthm - 2.0 * dc
    n2 = k2 * ((thm - tht) + tau * (dthm - dtht)) - (3.0 - lam) * dc
    ddtht = i11 * n1 + i12 * n2
    dthc = i21 * n1 + i22 * n2
    fe = ke * lam * l * (thc - the) + ve * lam * l * dthc  # eq. (4)
    gl = m * l * l * ddtht + lam * l * fe  # eq. (5)
    return ddtht, dthc, fe, gl


@njit(cache=True)
def link_contact(thm, dthm, tht, dtht, thc, m, l, c, tau, ke, ve, the, lam):
    """Contact at λl, eqs. (9), (11)–(13) solved as M·(θ̈t, θ̇c) = N.

    Returns (θ̈t, θ̇c, F_e, Γ_l): F_e of eq. (4) (on the environment) and
    Γ_l = m l² θ̈t + λl F_e of eq. (5). Kelvin–Voigt damping replaces every beam
    deflection δ by δ + τ δ̇, which adds (2c/l)τ to M₁₂ and (2c/l)τ θ̇m to N₁.
    """
    i11, i12, i21, i22 = contact_matrix_inverse(m, l, c, tau, ve, lam)
    return link_contact_minv(thm, dthm, tht, dtht, thc, m, l, c, tau, ke, ve, the, lam,
                             i11, i12, i21, i22)


@njit(cache=True, inline="always")
def link_consts(m, l, c, tau, ke, ve, the, lam, i11, i12, i21, i22):
    """The parameter products of :func:`link_outputs`, each formed exactly as
    :func:`link_contact_minv`, :func:`link_free` and :func:`free_contact_rate` form them
    (so :func:`link_outputs_k` on these is bit for bit those functions)."""
    l3 = lam * lam * lam * l
    k2 = 2.0 * c / l
    return (m * l * l,  # 0 m l²
            c,  # 1
            tau,  # 2
            k2,  # 3 2c/l
            k2 * tau,  # 4
            ke * l3,  # 5 k_e λ³l
            3.0 - lam,  # 6
            ke * lam * l,  # 7
            ve * lam * l,  # 8
            lam * l,  # 9
            the,  # 10
            i11, i12, i21, i22,  # 11..14 M⁻¹
            0.5 * lam * (3.0 - lam),  # 15 free-shape factor
            ke,  # 16
            ve)  # 17


@njit(cache=True, inline="always")
def link_outputs_k(thm, dthm, tht, dtht, thc, contact, C):
    """(θ̈t, θ̇c, F_e, Γ_l) as :func:`link_outputs`, with C = :func:`link_consts` (C may
    carry more entries after index 17)."""
    if contact:
        dc = C[5] * (thc - C[10])
        n1 = C[3] * (thm - thc) + C[4] * dthm - 2.0 * dc
        n2 = C[3] * ((thm - tht) + C[2] * (dthm - dtht)) - C[6] * dc
        ddtht = C[11] * n1 + C[12] * n2
        dthc = C[13] * n1 + C[14] * n2
        fe = C[7] * (thc - C[10]) + C[8] * dthc
        gl = C[0] * ddtht + C[9] * fe
        return ddtht, dthc, fe, gl
    tau = C[2]
    gl = C[1] * ((thm - tht) + tau * (dthm - dtht))
    ddtht = gl / C[0]
    dthc = dthm + C[15] * (dtht - dthm)
    if tau > 0.0:
        dthc = dthc - (thc - (thm + C[15] * (tht - thm))) / tau
    return ddtht, dthc, 0.0, gl


@njit(cache=True, inline="always")
def link_outputs(x, contact, p):
    """(θ̈t, θ̇c, F_e, Γ_l) of the plant's link in its current contact mode."""
    m = p[P_M]
    l = p[P_L]
    c = p[P_C]
    tau = p[P_TAU]
    lam = p[P_LAM]
    if contact:
        return link_contact_minv(x[X_THM], x[X_DTHM], x[X_THT], x[X_DTHT], x[X_THC],
                                 m, l, c, tau, p[P_KE], p[P_VE], p[P_THE], lam,
                                 p[P_MI11], p[P_MI12], p[P_MI21], p[P_MI22])
    ddtht, gl = link_free(x[X_THM], x[X_DTHM], x[X_THT], x[X_DTHT], m, l, c, tau)
    return ddtht, free_contact_rate(x[X_THM], x[X_DTHM], x[X_THT], x[X_DTHT], x[X_THC], lam,
                                    tau), 0.0, gl


@njit(cache=True, inline="always")
def _sign(v):
    return 1 if v >= 0.0 else -1


@njit(cache=True, inline="always")
def stick_margin(u, gl, p):
    """Torque the friction must hold for the motor to stay stuck (load side) [N·m], ≥ 0.

    Karnopp: |K n u − Γ_l|. Eq. (19) literal variant: the paper's test on |K n u| alone,
    and, as no law can start the motor against its net torque, also |K n u − Γ_l|:
    the motor breaks away only when both exceed Γ_c (spec §2, friction).
    """
    drive = p[P_K] * p[P_N] * u
    net = abs(drive - gl)
    if p[P_STICK_LAW] == 1.0:
        return min(abs(drive), net)
    return net


@njit(cache=True, inline="always")
def slip_direction(u, gl, p):
    """Mode a motor at rest takes: 0 (stuck) or the sign of its net torque K n u − Γ_l."""
    if stick_margin(u, gl, p) <= p[P_GC]:
        return 0
    return _sign(p[P_K] * p[P_N] * u - gl)


@njit(cache=True, inline="always")
def motor_accel(u, dthm, gl, slip, p):
    """θ̈m from eq. (18): J n² θ̈m = K n u − v n² θ̇m − Γ_c·slip − Γ_l (0 while stuck)."""
    if slip == 0:
        return 0.0
    n = p[P_N]
    return (p[P_K] * n * u - p[P_V] * n * n * dthm - p[P_GC] * slip - gl) / (p[P_J] * n * n)


@njit(cache=True, inline="always")
def rhs(x, mode, u, p, dx):
    """ẋ = f(x, mode, u) written into ``dx``."""
    if p[P_KIND] == PLANT_INTEGRATOR:
        dx[:] = 0.0
        dx[X_THM] = u
        return
    contact = mode[MODE_CONTACT]
    slip = mode[MODE_SLIP]
    ddtht, dthc, fe, gl = link_outputs(x, contact, p)
    dx[X_THM] = x[X_DTHM] if slip != 0 else 0.0
    dx[X_DTHM] = motor_accel(u, x[X_DTHM], gl, slip, p)
    dx[X_THT] = x[X_DTHT]
    dx[X_DTHT] = ddtht
    dx[X_THC] = dthc
    if contact:
        dx[X_S] = dthc
    else:
        dx[X_S] = -x[X_S] * p[P_KE] / p[P_VE]  # massless surface relaxing to θe


@njit(cache=True)
def event_values(x, mode, u, p, g):
    """Event functions; an event fires when its value goes from > 0 to ≤ 0.

    g[EV_CONTACT]    gap θe + s − θc (free motion)
    g[EV_SEPARATION] F_e (unilateral contact)
    g[EV_STOP]       slip·θ̇m (slipping motor)
    g[EV_BREAKAWAY]  Γ_c − |stick torque| (stuck motor)
    Inactive events hold +1.
    """
    for i in range(NEV):
        g[i] = 1.0
    if p[P_KIND] == PLANT_INTEGRATOR:
        return
    contact = mode[MODE_CONTACT]
    ddtht, dthc, fe, gl = link_outputs(x, contact, p)
    if contact == 0:
        g[EV_CONTACT] = p[P_THE] + x[X_S] - x[X_THC]
    elif p[P_BILATERAL] == 0.0:
        g[EV_SEPARATION] = fe
    if p[P_GC] > 0.0:
        if mode[MODE_SLIP] != 0:
            g[EV_STOP] = mode[MODE_SLIP] * x[X_DTHM]
        else:
            g[EV_BREAKAWAY] = p[P_GC] - stick_margin(u, gl, p)


@njit(cache=True)
def apply_event(ev, x, mode, u, p):
    """Switch the mode at an event; θc, θm and θt stay continuous."""
    if ev == EV_CONTACT:
        mode[MODE_CONTACT] = 1
        x[X_S] = x[X_THC] - p[P_THE]
    elif ev == EV_SEPARATION:
        mode[MODE_CONTACT] = 0
        if p[P_TAU] == 0.0:  # F_e = 0 puts θc on the static shape (up to round-off)
            x[X_THC] = free_shape_angle(x[X_THM], x[X_THT], p[P_LAM])
        x[X_S] = x[X_THC] - p[P_THE]  # the surface starts relaxing from the contact point
    elif ev == EV_STOP:
        x[X_DTHM] = 0.0
        ddtht, dthc, fe, gl = link_outputs(x, mode[MODE_CONTACT], p)
        mode[MODE_SLIP] = slip_direction(u, gl, p)
    elif ev == EV_BREAKAWAY:
        ddtht, dthc, fe, gl = link_outputs(x, mode[MODE_CONTACT], p)
        # at the crossing the margin equals Γ_c; the net torque gives the direction
        mode[MODE_SLIP] = _sign(p[P_K] * p[P_N] * u - gl)


@njit(cache=True, inline="always")
def stuck_load_torque(x, contact, p):
    """Γ_l the link puts on a stuck motor (the load side of the stick test)."""
    ddtht, dthc, fe, gl = link_outputs(x, contact, p)
    return gl


@njit(cache=True)
def initial_mode(x, p, mode):
    """Mode of an initial state: in contact if the free shape already touches the surface."""
    mode[MODE_CONTACT] = 0
    mode[MODE_SLIP] = 0
    if p[P_KIND] == PLANT_INTEGRATOR:
        mode[MODE_SLIP] = 1
        return
    x[X_THC] = free_shape_angle(x[X_THM], x[X_THT], p[P_LAM])
    if x[X_THC] >= p[P_THE] + x[X_S]:
        mode[MODE_CONTACT] = 1
        x[X_S] = x[X_THC] - p[P_THE]
    if x[X_DTHM] != 0.0 or p[P_GC] == 0.0:
        mode[MODE_SLIP] = _sign(x[X_DTHM])


@njit(cache=True)
def mechanical_energy(x, mode, p):
    """Kinetic + beam strain + surface spring energy [J] (dissipated by friction, v, v_e, τ)."""
    n = p[P_N]
    m = p[P_M]
    l = p[P_L]
    lam = p[P_LAM]
    kin = 0.5 * p[P_J] * n * n * x[X_DTHM] ** 2 + 0.5 * m * l * l * x[X_DTHT] ** 2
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


def plant_array(plant) -> np.ndarray:
    """Flatten validated :class:`flexarm.params.PlantParams` into the kernel's vector."""
    from .layout import NP, PLANT_LUMPED, fill_common_slots

    p = np.zeros(NP)
    p[P_KIND] = PLANT_LUMPED
    fill_common_slots(p, plant)
    return with_derived(p)


def with_derived(p: np.ndarray) -> np.ndarray:
    """Fill the derived slots (M⁻¹ of eq. 13) of a plant vector from its primary ones."""
    if p[P_KIND] != PLANT_INTEGRATOR:
        p[P_MI11], p[P_MI12], p[P_MI21], p[P_MI22] = contact_matrix_inverse(
            p[P_M], p[P_L], p[P_C], p[P_TAU], p[P_VE], p[P_LAM])
    return p


@njit(cache=True)
def contact_stiff_rate(m, l, c, tau, ke, ve, lam):
    """≈ |fastest eigenvalue| of contact at λl: |∂θ̇c/∂θc| of eq. (12) [1/s].

    Within 2 % of the true value for the paper's arm (−255 s⁻¹ at λ = 0.8,
    −1.7·10³ s⁻¹ at 0.95); used to choose sub-steps cheaply inside the kernel.
    """
    l3 = lam * lam * lam * l
    k2 = 2.0 * c / l
    m11 = m * l * lam * (3.0 - lam)
    m12 = 2.0 * ve * l3 + k2 * tau
    m21 = 2.0 * m * l
    m22 = (3.0 - lam) * ve * l3
    det = m11 * m22 - m12 * m21
    return abs((m11 * (-(3.0 - lam) * ke * l3) - m21 * (-k2 - 2.0 * ke * l3)) / det)
