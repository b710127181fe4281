"""Distributed-mass Euler–Bernoulli link on the motor hub, touching a surface at λl (PLANT_BEAM).

The same actuator, friction, amplifier and environment law as the lumped plant
(:mod:`flexarm.plant.lumped`); only the link differs: a uniform beam of mass per length
ρA with the tip mass m, clamped to the hub, discretised by the cubic Hermite elements
of :mod:`flexarm.plant.beam` and reduced to r mass-normalised modal coordinates η.

Model decisions
---------------
* **Stiffness**: EI = c l/3, so the beam has the lumped model's static tip stiffness
  (tip moment / tip-line rotation = c). With this EI the cantilever closed forms give the
  lumped model's static shapes exactly: θc − θm = −λ² l F/c at the loaded point,
  θt − θm = −λ²(3 − λ) l F/(2c) at the tip.
* **Kinematics**: y(x, t) = x θm + w(x, t), w = Σ φ_i(x) η_i (small angles, clamp in the
  rotating frame). An **angle of a point** is the angle of the line from the hub to it,
  as in the lumped model: θ(x) = θm + w(x)/x; θt = θ(l), θc = θ(λl).
* **Reduction**: the lowest ``n_modes`` clamped modes of the FE model plus, by default,
  a static-correction vector (the FE static shape under a point load at λl,
  M-orthogonalised to the modes), the span re-diagonalised so that η stays modal.
  With it, static contact deflections are those of the FE model (exact at the nodes
  for any n_modes); without it, truncated.
* **Hub coupling** (Lagrange): ``(J n² + J_beam) θ̈m + bᵀ η̈ = K n u − v n² θ̇m − Γ_F − λl F_e``,
  ``η̈ + D η̇ + Ω² η = −b θ̈m − φ_c F_e`` (D diagonal). Eliminating η̈:
  ``(J n² + J_eff) θ̈m = K n u − v n² θ̇m − Γ_F − Γ₀`` with J_eff = J_beam − bᵀb and
  Γ₀ = bᵀ(−D η̇ − Ω² η − φ_c F_e) + λl F_e the torque the beam puts on a *stuck* hub
  (used in the stick test, as Γ_l is in the lumped plant).
* **Coupling torque output** Γ_l: the root bending moment −EI w''(0) (sign: positive when
  the link lags the hub, as c(θm − θt) in the lumped plant), what a strain gauge at the
  root reads. In statics it equals λl F_e; dynamically it differs from the hub reaction
  J_eff θ̈m + Γ₀ by what the truncated modes miss.
* **Damping**: D_i = 2ζ ω_i + τ ω_i², ζ = ``BeamModelParams.modal_damping`` and τ the
  Kelvin–Voigt time of the link (``LinkParams.kelvin_voigt``; C = τK, as c → c(1 + τ d/dt)).
* **Environment**: F_e = k_e λl(θc − θe) + v_e λl θ̇c, unilateral or bilateral, the
  same surface state s and the same events as the lumped plant. Here θc is a function of
  the state (the contact point has mass), so tip contact λ = 1 is regular.

State ``x`` (size 2r + 3)

=========  ========  ============  ===================================================
slot       symbol    unit          meaning
=========  ========  ============  ===================================================
0          θm        rad           motor angle at the gear output (load side)
1          θ̇m        rad/s         motor rate
2 … r+1    η_i       m·kg^½        modal coordinates (mass-normalised modes)
r+2 … 2r+1 η̇_i       m·kg^½/s      modal rates
2r+2       θs − θe   rad           surface deflection (as in the lumped plant)
=========  ========  ============  ===================================================
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .._jit import INLINE_IN_LANES, njit
from .._tuples import from_array, into_array
from ..errors import ParameterError
from .beam import BeamProperties, assemble, rigid_body_coupling, shape_functions
from .layout import fill_common_slots
from .layout import (
    B_EI,
    B_JB,
    B_JEFF,
    B_NEL,
    B_NMODES,
    B_NR,
    B_RHOA,
    B_STATIC,
    B_XC,
    B_ZETA,
    BA_B,
    BA_DAMP,
    BA_GAUGE,
    BA_PHIC,
    BA_PHIT,
    BA_TIP0,
    BA_W2,
    EV_BREAKAWAY,
    EV_CONTACT,
    EV_SEPARATION,
    EV_STOP,
    MODE_CONTACT,
    MODE_SLIP,
    NB_ARRAYS,
    NBH,
    NEV,
    NP,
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
    P_N,
    P_STICK_LAW,
    P_TAU,
    P_THE,
    P_V,
    P_VE,
    PLANT_BEAM,
)
from . import lumped as lumped_events
from .lumped import _sign, slip_direction, stick_margin, stuck_slip, write_measurement

X_THM = 0
X_DTHM = 1
X_ETA = 2  # η_i at 2 + i, η̇_i at 2 + r + i, s at 2 + 2r


# --------------------------------------------------------------------------- compiled core
@njit(cache=True, inline=INLINE_IN_LANES)
def n_coords(p):
    """r, the number of modal coordinates."""
    return int(p[NP + B_NR])


@njit(cache=True, inline=INLINE_IN_LANES)
def _arr(p, j, r):
    """Start index in p of tail array j (BA_*)."""
    return NP + NBH + j * r


@njit(cache=True)
def state_size(p):
    return 2 * int(p[NP + B_NR]) + 3


@njit(cache=True)
def link_state(x, contact, p):
    """(θc, θ̇c, F_e, Γ₀): contact-point angle and rate, contact force, stuck-hub torque."""
    r = n_coords(p)
    xc = p[NP + B_XC]
    a_c = _arr(p, BA_PHIC, r)
    wc = 0.0
    dwc = 0.0
    for i in range(r):
        wc += p[a_c + i] * x[X_ETA + i]
        dwc += p[a_c + i] * x[X_ETA + r + i]
    thc = x[X_THM] + wc / xc
    dthc = x[X_DTHM] + dwc / xc
    fe = 0.0
    if contact:
        fe = p[P_KE] * xc * (thc - p[P_THE]) + p[P_VE] * xc * dthc
    a_w = _arr(p, BA_W2, r)
    a_d = _arr(p, BA_DAMP, r)
    a_b = _arr(p, BA_B, r)
    g0 = xc * fe
    for i in range(r):
        ri = -p[a_d + i] * x[X_ETA + r + i] - p[a_w + i] * x[X_ETA + i] - p[a_c + i] * fe
        g0 += p[a_b + i] * ri
    return thc, dthc, fe, g0


@njit(cache=True, inline=INLINE_IN_LANES)
def _motor_accel(u, dthm, g0, slip, p):
    """θ̈m: (J n² + J_eff) θ̈m = K n u − v n² θ̇m − Γ_c·slip − Γ₀ (0 while stuck)."""
    if slip == 0:
        return 0.0
    n = p[P_N]
    return ((p[P_K] * n * u - p[P_V] * n * n * dthm - p[P_GC] * slip - g0)
            / (p[P_J] * n * n + p[NP + B_JEFF]))


@njit(cache=True)
def rhs(x, mode, u, p, dx):
    """ẋ = f(x, mode, u) written into ``dx``."""
    r = n_coords(p)
    contact = mode[MODE_CONTACT]
    slip = mode[MODE_SLIP]
    thc, dthc, fe, g0 = link_state(x, contact, p)
    ddthm = _motor_accel(u, x[X_DTHM], g0, slip, p)
    dx[X_THM] = x[X_DTHM] if slip != 0 else 0.0
    dx[X_DTHM] = ddthm
    a_w = _arr(p, BA_W2, r)
    a_d = _arr(p, BA_DAMP, r)
    a_b = _arr(p, BA_B, r)
    a_c = _arr(p, BA_PHIC, r)
    for i in range(r):
        dx[X_ETA + i] = x[X_ETA + r + i]
        dx[X_ETA + r + i] = (-p[a_d + i] * x[X_ETA + r + i] - p[a_w + i] * x[X_ETA + i]
                             - p[a_c + i] * fe - p[a_b + i] * ddthm)
    js = X_ETA + 2 * r
    if contact:
        dx[js] = dthc
    else:
        dx[js] = -x[js] * p[P_KE] / p[P_VE]  # massless surface relaxing to θe


@njit(cache=True)
def event_values(x, mode, u, p, g):
    """Event functions as in :func:`flexarm.plant.lumped.event_values` (fire on > 0 → ≤ 0)."""
    for i in range(NEV):
        g[i] = 1.0
    contact = mode[MODE_CONTACT]
    thc, dthc, fe, g0 = link_state(x, contact, p)
    if contact == 0:
        g[EV_CONTACT] = p[P_THE] + x[X_ETA + 2 * n_coords(p)] - thc
    elif p[P_BILATERAL] == 0.0:
        g[EV_SEPARATION] = fe
    if p[P_GC] > 0.0:
        if mode[MODE_SLIP] != 0:
            g[EV_STOP] = mode[MODE_SLIP] * x[X_DTHM]
        else:
            g[EV_BREAKAWAY] = p[P_GC] - stick_margin(u, g0, p)


#: the contact flags as int64 values, not literals: numba would compile link_state again,
#: specialised, for each literal 0 or 1 passed to it
ZERO, ONE = np.int64(0), np.int64(1)


@njit(cache=True)
def apply_event(ev, x, mode, u, p):
    """Switch the mode at an event; the state is continuous (θc is not a state here)."""
    js = X_ETA + 2 * n_coords(p)
    if ev == EV_CONTACT:
        mode[MODE_CONTACT] = 1
        thc, dthc, fe, g0 = link_state(x, ONE, p)
        x[js] = thc - p[P_THE]
    elif ev == EV_SEPARATION:
        mode[MODE_CONTACT] = 0
        thc, dthc, fe, g0 = link_state(x, ZERO, p)
        x[js] = thc - p[P_THE]  # the surface starts relaxing from the contact point
    elif ev == EV_STOP:
        x[X_DTHM] = 0.0
        thc, dthc, fe, g0 = link_state(x, mode[MODE_CONTACT], p)
        mode[MODE_SLIP] = slip_direction(u, g0, p)
    elif ev == EV_BREAKAWAY:
        thc, dthc, fe, g0 = link_state(x, mode[MODE_CONTACT], p)
        mode[MODE_SLIP] = _sign(p[P_K] * p[P_N] * u - g0)


@njit(cache=True, inline=INLINE_IN_LANES)
def stuck_load_torque(x, contact, p):
    """Γ₀, the torque the beam puts on a stuck hub (the load side of the stick test)."""
    thc, dthc, fe, g0 = link_state(x, contact, p)
    return g0


@njit(cache=True)
def initial_mode(x, p, mode):
    """In contact if the initial shape already touches the surface; slip as the lumped plant."""
    mode[MODE_CONTACT] = 0
    mode[MODE_SLIP] = 0
    js = X_ETA + 2 * n_coords(p)
    thc, dthc, fe, g0 = link_state(x, ZERO, p)
    if thc >= p[P_THE] + x[js]:
        mode[MODE_CONTACT] = 1
        x[js] = thc - p[P_THE]
    if x[X_DTHM] != 0.0 or p[P_GC] == 0.0:
        mode[MODE_SLIP] = _sign(x[X_DTHM])


@njit(cache=True)
def outputs(x, mode, p, y):
    """(θm, θ̇m, θt, θ̇t, θc, θ̇c, F_e, Γ_l, contact, slip) into y; Γ_l = −EI w''(0)."""
    r = n_coords(p)
    contact = mode[MODE_CONTACT]
    thc, dthc, fe, g0 = link_state(x, contact, p)
    a_t = _arr(p, BA_PHIT, r)
    a_g = _arr(p, BA_GAUGE, r)
    wt = 0.0
    dwt = 0.0
    gl = 0.0
    for i in range(r):
        wt += p[a_t + i] * x[X_ETA + i]
        dwt += p[a_t + i] * x[X_ETA + r + i]
        gl += p[a_g + i] * x[X_ETA + i]
    l = p[P_L]
    write_measurement(y, x[X_THM], x[X_DTHM], x[X_THM] + wt / l, x[X_DTHM] + dwt / l, thc, dthc,
                      fe, gl, contact, mode[MODE_SLIP])


@njit(cache=True)
def hub_torque(x, mode, u, p):
    """Γ_l as the hub reaction J_eff θ̈m + Γ₀ (the torque the motor feels) [N·m]."""
    thc, dthc, fe, g0 = link_state(x, mode[MODE_CONTACT], p)
    return p[NP + B_JEFF] * _motor_accel(u, x[X_DTHM], g0, mode[MODE_SLIP], p) + g0


@njit(cache=True)
def mechanical_energy(x, mode, p):
    """Kinetic + strain + surface-spring energy [J] (dissipated by friction, v, v_e, D)."""
    r = n_coords(p)
    n = p[P_N]
    dthm = x[X_DTHM]
    a_w = _arr(p, BA_W2, r)
    a_b = _arr(p, BA_B, r)
    e = 0.5 * (p[P_J] * n * n + p[NP + B_JB]) * dthm * dthm
    for i in range(r):
        v = x[X_ETA + r + i]
        e += dthm * p[a_b + i] * v + 0.5 * v * v + 0.5 * p[a_w + i] * x[X_ETA + i] ** 2
    xs = p[NP + B_XC] * x[X_ETA + 2 * r]
    return e + 0.5 * p[P_KE] * xs * xs


# --------------------------------------------------------------------------- model hooks
# The link-model interface of flexarm.plant.model over the array functions above (the
# one definition of the beam): the state tuple is copied into scratch arrays carried in C.
NAME = "beam"
KIND = PLANT_BEAM
EVENTS, EVENT_TOL = lumped_events.EVENTS, lumped_events.EVENT_TOL  # the common event table


@njit(cache=True, inline=INLINE_IN_LANES)
def consts(p, u):
    """Hook: (p, u, state scratch, rate scratch, mode scratch, event scratch)."""
    n = state_size(p)
    return p, u, np.empty(n), np.empty(n), np.zeros(2, dtype=np.int64), np.empty(NEV)


@njit(cache=True, inline=INLINE_IN_LANES)
def _load(x, contact, slip, C):
    xa = C[2]
    into_array(x, xa)
    md = C[4]
    md[MODE_CONTACT] = contact
    md[MODE_SLIP] = slip
    return xa, md


@njit(cache=True, inline=INLINE_IN_LANES)
def link(x, contact, C):
    """Hook: (θc, θ̇c, F_e, Γ₀) of :func:`link_state`."""
    xa, md = _load(x, contact, 0, C)
    return link_state(xa, contact, C[0])


@njit(cache=True, inline=INLINE_IN_LANES)
def deriv(x, contact, slip, C, aux):
    xa, md = _load(x, contact, slip, C)
    rhs(xa, md, C[1], C[0], C[3])
    return from_array(C[3], x)


@njit(cache=True, inline=INLINE_IN_LANES)
def events(x, contact, slip, C, aux):
    xa, md = _load(x, contact, slip, C)
    g = C[5]
    event_values(xa, md, C[1], C[0], g)
    return g[0], g[1], g[2], g[3]


@njit(cache=True, inline=INLINE_IN_LANES)
def reset(ev, x, contact, slip, C):
    xa, md = _load(x, contact, slip, C)
    apply_event(np.int64(ev), xa, md, C[1], C[0])  # not a literal: one compile (ZERO below)
    return from_array(xa, x), md[MODE_CONTACT], md[MODE_SLIP]


@njit(cache=True, inline=INLINE_IN_LANES)
def input_jump(x, contact, slip, C, aux):
    """Hook: slip mode at a sample instant (the lumped plant's stick law on Γ₀)."""
    p = C[0]
    if slip != 0:
        return slip
    if p[P_GC] == 0.0:
        return 1
    return stuck_slip(p[P_K] * p[P_N] * C[1], aux[3], p[P_GC], p[P_STICK_LAW])


@njit(cache=True, inline=INLINE_IN_LANES)
def measure(x, contact, slip, C, aux, y):
    xa, md = _load(x, contact, slip, C)
    outputs(xa, md, C[0], y)


def state_names(p: np.ndarray) -> tuple[str, ...]:
    r = int(p[NP + B_NR])
    return ("θm", "θ̇m", *(f"η{i + 1}" for i in range(r)), *(f"η̇{i + 1}" for i in range(r)),
            "s")


# --------------------------------------------------------------------------- Python side
def beam_properties(p: np.ndarray):
    """:class:`~flexarm.plant.beam.BeamProperties` of a beam plant vector (EI = c l/3)."""
    l = float(p[P_L])
    return BeamProperties(length=l, flexural_rigidity=float(p[P_C]) * l / 3.0,
                          mass_per_length=float(p[NP + B_RHOA]), tip_mass=float(p[P_M]),
                          n_elements=int(p[NP + B_NEL]))


def _point_load_vector(props, x: float) -> np.ndarray:
    """Consistent nodal load N(x)ᵀ of a unit transverse force at x (clamped DOFs removed)."""
    nodes = props.nodes
    e = min(int(np.searchsorted(nodes, x, side="right")) - 1, nodes.size - 2)
    h = nodes[e + 1] - nodes[e]
    f = np.zeros(2 * nodes.size)
    f[2 * e: 2 * e + 4] = shape_functions((x - nodes[e]) / h, h)
    return f[2:]


def n_reduced(n_elements: int, n_modes: int, static_correction: bool) -> int:
    """r: the kept modes, plus the static-correction vector when it adds to their span."""
    return n_modes + (1 if static_correction and n_modes < 2 * n_elements else 0)


def reduction(p: np.ndarray) -> dict[str, np.ndarray]:
    """Modal reduction of the FE beam for plant vector p (primary slots only are read).

    Returns the basis ``phi`` (2n_el × r, Φᵀ M Φ = I, Φᵀ K Φ = diag ω²), the FE matrices
    and the tail quantities (names as the ``BA_*``/``B_*`` slots, lower case).
    """
    props = beam_properties(p)
    M, K = assemble(props)
    b_fe, j_beam = rigid_body_coupling(props)
    n = M.shape[0]
    n_modes = int(p[NP + B_NMODES])
    if not 1 <= n_modes <= n:
        raise ParameterError(f"beam.n_modes = {n_modes}: must lie in [1, 2·n_elements = {n}]")
    l = props.length
    xc = float(p[P_LAM]) * l
    # inverse pencil M φ = ω⁻² K φ resolves the lowest modes accurately (see beam.py)
    _, vecs = scipy.linalg.eigh(M, K, subset_by_index=[n - n_modes, n - 1])
    basis = vecs[:, ::-1]
    fc = _point_load_vector(props, xc)
    if n_reduced(props.n_elements, n_modes, bool(p[NP + B_STATIC])) > n_modes:
        psi = np.linalg.solve(K, fc)  # static shape under a unit load at λl
        basis = np.column_stack([basis, psi])
    # re-diagonalise on the span (orthonormal in M) so that η stays modal and mass-normalised
    q, _ = np.linalg.qr(basis)
    kr = q.T @ K @ q
    mr = q.T @ M @ q
    w2, v = scipy.linalg.eigh(0.5 * (kr + kr.T), 0.5 * (mr + mr.T))
    phi = q @ v
    phi /= np.sqrt(np.einsum("ij,ik,kj->j", phi, M, phi))
    w2 = np.einsum("ij,ik,kj->j", phi, K, phi)
    # sign: positive tip deflection per mode (cosmetic, keeps outputs readable)
    sgn = np.where(phi[n - 2] < 0.0, -1.0, 1.0)
    phi *= sgn
    h = l / props.n_elements
    EI = props.flexural_rigidity
    gauge = -EI * (6.0 * phi[0] / h**2 - 2.0 * phi[1] / h)  # −EI w''(0) from element 1
    b = phi.T @ b_fe
    # static tip-load shape with unit tip-angle deflection, projected (M-orthogonally)
    e_tip = np.zeros(n)
    e_tip[n - 2] = 1.0
    qt = np.linalg.solve(K, e_tip)
    qt *= l / qt[n - 2]
    tip0 = phi.T @ M @ qt
    tau = float(p[P_TAU])
    zeta = float(p[NP + B_ZETA])
    w = np.sqrt(w2)
    return {
        "phi": phi, "M": M, "K": K, "w2": w2, "damp": 2.0 * zeta * w + tau * w2, "b": b,
        "phic": fc @ phi, "phit": phi[n - 2].copy(), "gauge": gauge, "tip0": tip0,
        "jb": j_beam, "jeff": j_beam - float(b @ b), "xc": xc, "ei": EI,
    }


def with_derived(p: np.ndarray) -> np.ndarray:
    """A beam plant vector with its derived tail recomputed from the primary slots."""
    red = reduction(p)
    r = red["w2"].size
    head = np.array(p[: NP + NBH], dtype=float)
    out = np.zeros(NP + NBH + NB_ARRAYS * r)
    out[: NP + NBH] = head
    out[NP + B_NR] = r
    out[NP + B_JB] = red["jb"]
    out[NP + B_JEFF] = red["jeff"]
    out[NP + B_XC] = red["xc"]
    out[NP + B_EI] = red["ei"]
    for j, key in ((BA_W2, "w2"), (BA_DAMP, "damp"), (BA_B, "b"), (BA_PHIC, "phic"),
                   (BA_PHIT, "phit"), (BA_GAUGE, "gauge"), (BA_TIP0, "tip0")):
        out[NP + NBH + j * r: NP + NBH + (j + 1) * r] = red[key]
    return out


def plant_array(plant) -> np.ndarray:
    """Kernel vector of validated :class:`~flexarm.params.PlantParams`, ``link_model="beam"``."""
    # the common slots mean what they mean for the lumped plant; M⁻¹ slots stay 0 (unused)
    bm = plant.beam
    p = np.zeros(NP + NBH)
    p[P_KIND] = PLANT_BEAM
    fill_common_slots(p, plant)
    p[NP + B_RHOA] = bm.mass_per_length
    p[NP + B_NEL] = bm.n_elements
    p[NP + B_NMODES] = bm.n_modes
    p[NP + B_ZETA] = bm.modal_damping
    p[NP + B_STATIC] = 1.0 if bm.static_correction else 0.0
    return with_derived(p)


def tail(p: np.ndarray, j: int) -> np.ndarray:
    """Tail array j (``BA_*``) of a beam plant vector (a view)."""
    r = int(p[NP + B_NR])
    return p[NP + NBH + j * r: NP + NBH + (j + 1) * r]


def initial_state(p: np.ndarray, initial) -> np.ndarray:
    """State of an InitialState: hub angle/rate, and a tip deflection θt − θm (rate
    θ̇t − θ̇m) carried by the static tip-load shape projected on the modes (scaled so that
    the tip angle and rate are exact)."""
    r = int(p[NP + B_NR])
    x = np.zeros(2 * r + 3)
    x[X_THM] = initial.motor_angle
    x[X_DTHM] = initial.motor_rate
    tip0 = tail(p, BA_TIP0)
    tip0 = tip0 * (float(p[P_L]) / float(tail(p, BA_PHIT) @ tip0))  # exact tip angle
    x[X_ETA: X_ETA + r] = tip0 * (initial.tip_angle - initial.motor_angle)
    x[X_ETA + r: X_ETA + 2 * r] = tip0 * (initial.tip_rate - initial.motor_rate)
    return x


def modal_frequencies(p: np.ndarray) -> np.ndarray:
    """ω_i of the reduced clamped beam (hub held) [rad/s]."""
    return np.sqrt(tail(p, BA_W2))

