"""Block IV: adaptive PID sliding-mode control with a disturbance observer (APIDSMC + DO).

Discrete at T with zero-order hold; Blocks II (target impedance) and III
(fictitious arm, λ̂) run inside the same compiled step. Read as in spec §3–§5:

* y = θt^f while the fictitious arm is free, θc^f in contact (option: θm, eq. 27 literally)
* e = θr − y, E = ∫e, θ̇er = θ̇r + k1 e + k0 E, σ = ẏ − θ̇er, θ̈er = θ̈r + k1 ė + k0 e
* a = −v n²/(J n² + m l²), b = K n/(J n² + m l²), z = −λ̂ l F̂e/(J n² + m l²)    (27)
* u_PID = (K_P e + K_I E + K_D ė)/b                                           (35)
* u_s = −(a ẏ + z − θ̈er + k_s σ + k_st sat(σ/φ))/b                             (36)
* ê = d̂ + (∂p/∂σ)σ, u_n = −ê/b                                                 (38, 43)
* d̂' = −(∂p/∂σ)(a ẏ + b u_applied + z − θ̈er + ê)                               (45)
* K̇_P = −η1 σ e, K̇_I = −η2 σ E, K̇_D = −η3 σ ė                                  (39)

Every integrator state at t_k depends only on samples before t_k (forward Euler:
E_{k+1} = E_k + T e_k, the same for K_P, K_I, K_D and d̂).
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from .._jit import INLINE_IN_LANES, njit
from .._scalar import clip
from .._memo import by_identity
from ..estimation.fictitious_arm import (
    F_CONTACT,
    F_NEV,
    F_S,
    FICT_MAX_SWITCHES,
    check_fictitious_arm,
    F_DTHT,
    F_THC,
    F_THT,
    NF,
    fict_advance,
    fict_consts,
    fict_matrix_inverse,
    fict_outputs,
    fict_start,
    fict_store,
    fict_substeps,
    update_contact_ratio,
)
from ..params import PlantParams, preset_table
from ..plant.layout import (
    NP,
    P_J,
    P_K,
    P_KE,
    P_L,
    P_M,
    P_N,
    P_THE,
    P_USAT,
    P_V,
    Y_DTHM,
    Y_FE,
    Y_GL,
    Y_THM,
)
from ..plant.lumped import plant_array
from ..plant import _advance as lumped_advance
from .base import CompiledController, Internal, LaneForm
from .impedance import (
    check_target_stiffness,
    impedance_accel,
    impedance_advance,
    target_stiffness,
)
from .task import ImpedanceTask
from .trajectory import NTRAJ, trajectory

# ---- parameter vector layout: nominal plant vector, then these
(C_T, C_K0, C_K1, C_ETA1, C_ETA2, C_ETA3, C_KS, C_KST, C_PHI, C_DPDS, C_USE_DO, C_FF,
 C_YMODE, C_FMODE, C_FD, C_THD, C_ALPHA, C_LMIN, C_LMAX, C_GBOUND, C_KDR, C_KMR,
 C_KP0, C_KI0, C_KD0, C_LAM0) = range(NP, NP + 26)
C_TRAJ = NP + 26
NCP = C_TRAJ + NTRAJ

FF_SIGNED, FF_ABS, FF_NONE = 0, 1, 2
Y_FICTITIOUS, Y_MOTOR = 0, 1
F_ESTIMATE, F_SENSOR = 0, 1

# ---- state vector layout
(S_E, S_KP, S_KI, S_KD, S_DHAT, S_EPS, S_DEPS, S_LAM, S_THM_PREV, S_STARTED) = range(10)
S_F = 10  # fictitious-arm state (NF slots)
S_W = S_F + NF  # cache of the fictitious arm at one λ̂ (6 slots):
S_C_LAM = S_W  # the λ̂ it holds for (0: none yet; λ̂ > 0 always)
S_C_NSUB = S_W + 1  # fict_substeps at that λ̂
S_C_MI = S_W + 2  # M⁻¹ of eq. (13) at that λ̂ (4 slots)
NCS = S_W + 6

INTERNALS = (
    Internal("theta_d", "rad", "desired angle θd, eq. (56)"),
    Internal("theta_ref", "rad", "reference angle θr = θd − ε (Block II)"),
    Internal("theta_ref_rate", "rad/s", "reference rate θ̇r"),
    Internal("controlled_angle", "rad", "controlled angle y (fictitious θt or θc)"),
    Internal("error", "rad", "tracking error e = θr − y"),
    Internal("error_integral", "rad s", "integral of the error E"),
    Internal("sigma", "rad/s", "sliding surface σ"),
    Internal("K_P", "1/s2", "adaptive gain K_P, eq. (39)"),
    Internal("K_I", "1/s3", "adaptive gain K_I, eq. (39)"),
    Internal("K_D", "1/s", "adaptive gain K_D, eq. (39)"),
    Internal("d_hat", "rad/s2", "observer state d̂, eq. (45)"),
    Internal("e_hat", "rad/s2", "disturbance estimate ê, eq. (38)"),
    Internal("u_pid", "V", "PID part u_PID, eq. (35)"),
    Internal("u_s", "V", "sliding-mode part u_s, eq. (36)"),
    Internal("u_n", "V", "observer part u_n, eq. (43)"),
    Internal("lambda_hat", "1", "estimated contact ratio λ̂, eq. (24)"),
    Internal("force_estimate", "N", "force F̂e fed to Block II"),
    Internal("target_stiffness", "N/rad", "target stiffness k_p, eq. (23)"),
    Internal("fict_tip_angle", "rad", "fictitious arm tip angle θt^f"),
    Internal("fict_contact_angle", "rad", "fictitious arm contact-point angle θc^f"),
    Internal("fict_contact", "1", "fictitious arm in contact (1) or free (0)"),
    Internal("fict_coupling_torque", "N m", "fictitious arm coupling torque Γ_l^f"),
)
INTERNAL_NAMES = tuple(i.name for i in INTERNALS)


@njit(cache=True)
def _sat(v):
    return clip(v, -1.0, 1.0)


@njit(cache=True, inline=INLINE_IN_LANES)
def block3_begin(T, pn, cs):
    """Block III before its fictitious arm moves: the cache at the current λ̂ (M⁻¹ of eq.
    13 and the sub-step count, recomputed when λ̂ moved). Returns (C3, nsub): the lumped
    model's interval constants of the fictitious arm and its sub-steps for this sample.

    Block III's state: the fictitious-arm slice ``cs[S_F:S_F + NF]``, λ̂ (S_LAM), θm(t_{k−1})
    (S_THM_PREV) and the cache at one λ̂ (S_C_…); :func:`apidsmc_step` and its lane form
    move the arm between :func:`block3_begin` and :func:`block3_end`."""
    lam = cs[S_LAM]
    if cs[S_C_LAM] != lam:  # λ̂ moved: M⁻¹ and the sub-step count at the new λ̂
        i11, i12, i21, i22 = fict_matrix_inverse(pn, lam)
        cs[S_C_MI] = i11
        cs[S_C_MI + 1] = i12
        cs[S_C_MI + 2] = i21
        cs[S_C_MI + 3] = i22
        cs[S_C_NSUB] = fict_substeps(pn, lam, T, (i11, i12, i21, i22))
        cs[S_C_LAM] = lam
    mi = (cs[S_C_MI], cs[S_C_MI + 1], cs[S_C_MI + 2], cs[S_C_MI + 3])
    return fict_consts(pn, lam, mi), int(cs[S_C_NSUB])


@njit(cache=True, inline=INLINE_IN_LANES)
def block3_end(k, thm, gl_meas, T, pn, cp, cs, C3):
    """Block III after its fictitious arm moved over [t_{k−1}, t_k]: its outputs, then eq.
    (24). Returns (λ̂, θ̇c^f, F̂e, Γ_l^f)."""
    # (every load and store unconditional, the choices selects: a lane loop vectorises it)
    f = cs[S_F:S_F + NF]
    lam = cs[S_LAM]
    thm_prev = cs[S_THM_PREV]
    dthm_f = (thm - thm_prev) / T if k > 0 else 0.0
    ddtht_f, dthc_f, fe_f, gl_f = fict_outputs(f, thm, dthm_f, C3)
    moved = update_contact_ratio(lam, cp[C_ALPHA], gl_f, gl_meas, cp[C_LMIN], cp[C_LMAX])
    lam = moved if f[F_CONTACT] > 0.5 else lam  # eq. (24) while the fictitious arm touches
    cs[S_LAM] = lam
    cs[S_THM_PREV] = thm
    return lam, dthc_f, fe_f, gl_f


@njit(cache=True, inline=INLINE_IN_LANES)
def block2_impedance(t, force, lam, pn, cp, cs):
    """Block II: the target impedance (eq. 20) with k_p of eq. (23) turns θd(t) and the
    force into the reference θr = θd − ε. Its state: ε, ε̇ (S_EPS, S_DEPS), advanced here
    for the next sample. Returns (θd, θr, θ̇r, θ̈r, k_p)."""
    kp = target_stiffness(cp[C_FD], pn[P_KE], lam, pn[P_L], cp[C_THD], pn[P_THE])
    thd, dthd, ddthd = trajectory(cp[C_TRAJ:C_TRAJ + NTRAJ], t)
    eps = cs[S_EPS]
    deps = cs[S_DEPS]
    ddeps = impedance_accel(eps, deps, force, kp, cp[C_KDR], cp[C_KMR])
    cs[S_EPS], cs[S_DEPS] = impedance_advance(eps, deps, force, kp, cp[C_KDR], cp[C_KMR],
                                              cp[C_T], 1)
    return thd, thd - eps, dthd - deps, ddthd - ddeps, kp


@njit(cache=True, inline=INLINE_IN_LANES)
def observer_estimate(sigma, cp, cs):
    """The disturbance observer's estimate ê = d̂ + (∂p/∂σ)σ (eq. 38); 0 when it is off."""
    e_hat = cs[S_DHAT] + cp[C_DPDS] * sigma
    return e_hat if cp[C_USE_DO] != 0.0 else 0.0


@njit(cache=True, inline=INLINE_IN_LANES)
def observer_update(T, a, dyc, b, ua, z, ddther, e_hat, cp, cs):
    """d̂ for the next sample, eq. (45) by forward Euler, with the applied voltage (kept
    when the observer is off)."""
    d_hat = cs[S_DHAT]
    moved = d_hat + T * (-cp[C_DPDS] * (a * dyc + b * ua + z - ddther + e_hat))
    cs[S_DHAT] = moved if cp[C_USE_DO] != 0.0 else d_hat


@njit(cache=True, inline=INLINE_IN_LANES)
def block4_position(yc, dyc, thr, dthr, ddthr, force, lam, T, pn, cp, cs):
    """Block IV: the adaptive PID sliding-mode law (eqs. 27, 35, 36, 39) with the observer
    (eqs. 38, 43, 45). Its state: E (S_E), K_P, K_I, K_D, and the observer's d̂.
    Returns (u, e, E, σ, u_PID, u_s, u_n, ê)."""
    l = pn[P_L]
    n = pn[P_N]
    inertia = pn[P_J] * n * n + pn[P_M] * l * l
    a = -pn[P_V] * n * n / inertia
    b = pn[P_K] * n / inertia
    z = -lam * l * force / inertia
    e = thr - yc
    de = dthr - dyc
    E = cs[S_E]
    dther = dthr + cp[C_K1] * e + cp[C_K0] * E
    sigma = dyc - dther
    ddther = ddthr + cp[C_K1] * de + cp[C_K0] * e
    KP = cs[S_KP]
    KI = cs[S_KI]
    KD = cs[S_KD]
    u_pid = (KP * e + KI * E + KD * de) / b
    ffm = cp[C_FF]
    if ffm == FF_SIGNED:
        ff = -ddther
    elif ffm == FF_ABS:
        ff = -abs(dther)
    else:
        ff = 0.0
    u_s = -(a * dyc + z + ff + cp[C_KS] * sigma + cp[C_KST] * _sat(sigma / cp[C_PHI])) / b
    e_hat = observer_estimate(sigma, cp, cs)
    u_n = -e_hat / b
    u = u_pid + u_s + u_n
    usat = pn[P_USAT]
    ua = clip(u, -usat, usat)
    # ---- updates for the next sample (forward Euler)
    observer_update(T, a, dyc, b, ua, z, ddther, e_hat, cp, cs)
    KP -= T * cp[C_ETA1] * sigma * e
    KI -= T * cp[C_ETA2] * sigma * E
    KD -= T * cp[C_ETA3] * sigma * de
    gb = cp[C_GBOUND]
    if gb > 0.0:
        KP = clip(KP, -gb, gb)
        KI = clip(KI, -gb, gb)
        KD = clip(KD, -gb, gb)
    cs[S_KP] = KP
    cs[S_KI] = KI
    cs[S_KD] = KD
    cs[S_E] = E + T * e
    return u, e, E, sigma, u_pid, u_s, u_n, e_hat


@njit(cache=True, inline=INLINE_IN_LANES)
def step_start(y, cp, cs):
    """The first sample: the fictitious arm starts at rest on the measured motor angle,
    the gains and λ̂ at their initial values."""
    if cs[S_STARTED] == 0.0:
        thm = y[Y_THM]
        f = cs[S_F:S_F + NF]
        cs[S_STARTED] = 1.0
        cs[S_THM_PREV] = thm
        f[F_THT] = thm
        f[F_DTHT] = 0.0
        f[F_THC] = thm
        cs[S_KP] = cp[C_KP0]
        cs[S_KI] = cp[C_KI0]
        cs[S_KD] = cp[C_KD0]
        cs[S_LAM] = cp[C_LAM0]


@njit(cache=True, inline=INLINE_IN_LANES)
def step_after_arm(k, t, y, cp, cs, out, C3):
    """The sample once Block III's fictitious arm has moved: the rest of Block III, then
    Blocks II → IV (+ observer); returns the commanded voltage."""
    T = cp[C_T]
    pn = cp[:NP]
    thm = y[Y_THM]
    f = cs[S_F:S_F + NF]
    lam, dthc_f, fe_f, gl_f = block3_end(k, thm, y[Y_GL], T, pn, cp, cs, C3)
    fe_sensor = y[Y_FE]
    force = fe_f if cp[C_FMODE] == F_ESTIMATE else fe_sensor
    thd, thr, dthr, ddthr, kp = block2_impedance(t, force, lam, pn, cp, cs)
    # y: θm (eq. 27 literally), else θc^f in contact, θt^f free (loads first, then selects)
    motor = cp[C_YMODE] == Y_MOTOR
    touching = f[F_CONTACT] > 0.5
    dthm, thc_f, tht_f, dtht_f = y[Y_DTHM], f[F_THC], f[F_THT], f[F_DTHT]
    yc = thm if motor else (thc_f if touching else tht_f)
    dyc = dthm if motor else (dthc_f if touching else dtht_f)
    u, e, E, sigma, u_pid, u_s, u_n, e_hat = block4_position(yc, dyc, thr, dthr, ddthr, force,
                                                             lam, T, pn, cp, cs)
    write_internals(out, thd, thr, dthr, yc, e, E, sigma, cs, e_hat, u_pid, u_s, u_n, lam,
                    force, kp, f, gl_f)
    return u


@njit(cache=True)
def apidsmc_step(k, t, y, cp, cs, out):
    """One sample of Blocks III → II → IV (+ observer); returns the commanded voltage.

    Each block is its own compiled piece with its own state slots (above): a controller
    that keeps some blocks and replaces others composes them the same way.
    """
    step_start(y, cp, cs)
    T = cp[C_T]
    C3, nsub = block3_begin(T, cp[:NP], cs)
    if k > 0 and fict_advance(cs[S_F:S_F + NF], cs[S_THM_PREV], y[Y_THM], T, C3, nsub) < 0:
        return np.nan  # the fictitious arm chatters: fail the run (status diverged)
    return step_after_arm(k, t, y, cp, cs, out, C3)


# ---- the lane form of apidsmc_step (control.base.LaneForm): the same pieces, with the
# fictitious arm's advance taken by the lockstep batch's lanes
@njit(cache=True, inline=INLINE_IN_LANES)
def lanes_begin(k, t, y, cp, cs):
    """:func:`apidsmc_step` up to the fictitious arm's advance: (go, x, contact, slip, C,
    nsub, dt) of the lumped model to advance over [0, dt] (go: k > 0)."""
    step_start(y, cp, cs)
    T = cp[C_T]
    C3, nsub = block3_begin(T, cp[:NP], cs)
    f = cs[S_F:S_F + NF]
    if k > 0:
        x, contact, n_ev = fict_start(f, cs[S_THM_PREV], y[Y_THM], T)
    else:  # not advanced at the first sample: its own state, which lanes_end stores back
        x = (f[0], f[1], f[F_THT], f[F_DTHT], f[F_THC], f[F_S])
        contact = 1 if f[F_CONTACT] > 0.5 else 0
    return k > 0, x, contact, 1, C3, nsub, T


@njit(cache=True, inline=INLINE_IN_LANES)
def lanes_events(cs):
    """The fictitious arm's switch counters (zeroed by :func:`lanes_begin`)."""
    return cs[S_F + F_NEV:S_F + F_NEV + 2]


@njit(cache=True, inline=INLINE_IN_LANES)
def lanes_end(k, t, y, cp, cs, out, x, contact, slip, C3, failed):
    """:func:`apidsmc_step` from the fictitious arm's advance on (its state x, contact;
    ``failed``: it chattered).

    Branch-free for the lockstep batch's lane loop: the state is stored back at k = 0 too
    (:func:`lanes_begin` gave it unchanged), and a failed lane computes the rest of the
    step too but returns NaN (the run ends there as diverged, its controller state never
    read again) — what :func:`apidsmc_step` returns."""
    fict_store(cs[S_F:S_F + NF], x, contact)
    u = step_after_arm(k, t, y, cp, cs, out, C3)
    return np.nan if failed else u


apidsmc_step_lanes = LaneForm(advance=lumped_advance, begin=lanes_begin, events=lanes_events,
                              end=lanes_end, max_events=FICT_MAX_SWITCHES)


@njit(cache=True, inline=INLINE_IN_LANES)
def write_internals(out, thd, thr, dthr, yc, e, E, sigma, cs, e_hat, u_pid, u_s, u_n, lam,
                    force, kp, f, gl_f):
    """The logged internals (:data:`INTERNALS`, in order), one store each (no loop over a
    tuple: a lane loop stays branch-free)."""
    out[0] = thd
    out[1] = thr
    out[2] = dthr
    out[3] = yc
    out[4] = e
    out[5] = E
    out[6] = sigma
    out[7] = cs[S_KP]
    out[8] = cs[S_KI]
    out[9] = cs[S_KD]
    out[10] = cs[S_DHAT]
    out[11] = e_hat
    out[12] = u_pid
    out[13] = u_s
    out[14] = u_n
    out[15] = lam
    out[16] = force
    out[17] = kp
    out[18] = f[F_THT]
    out[19] = f[F_THC]
    out[20] = f[F_CONTACT]
    out[21] = gl_f


_PAPER = preset_table("paper")


@by_identity()
def _nominal_array(nominal) -> np.ndarray:
    """The kernel vector of a controller's nominal plant, built once per nominal object
    (a study's variants share their controller and its model)."""
    return plant_array(nominal)


class APIDSMC(ImpedanceTask, CompiledController):
    """The paper's impedance controller: Blocks II–IV with the fictitious arm of Block III.

    Defaults are the paper preset (Table II converted by the per-degree rule, spec §1)
    and the spec's readings for what the paper leaves open. ``nominal`` is the
    plant model the controller and the fictitious arm believe in; the simulated
    plant may differ from it.
    """

    step_function: ClassVar = apidsmc_step
    internals: ClassVar[tuple[Internal, ...]] = INTERNALS

    nominal: PlantParams = Field(description="plant model used by the controller and Block III")
    k0: float = Field(_PAPER["k0"], gt=0, description="k_0 of θ̇er [1/s²]")
    k1: float = Field(_PAPER["k1"], gt=0, description="k_1 of θ̇er [1/s]")
    KP0: float = Field(_PAPER["KP0"], description="K_P(0) [1/s²]")
    KI0: float = Field(_PAPER["KI0"], description="K_I(0) [1/s³]")
    KD0: float = Field(_PAPER["KD0"], description="K_D(0) [1/s]")
    eta1: float = Field(_PAPER["eta1"], ge=0, description="η1 of eq. (39) [1/(s²·rad²)]")
    eta2: float = Field(_PAPER["eta2"], ge=0, description="η2 of eq. (39)")
    eta3: float = Field(_PAPER["eta3"], ge=0, description="η3 of eq. (39)")
    k_s: float = Field(_PAPER["k_s"], ge=0, description="k_s of eq. (36) [1/s]")
    k_st: float = Field(_PAPER["k_st"], ge=0, description="k_st of eq. (36) [rad/s²]")
    boundary_layer: float = Field(_PAPER["phi"], gt=0, description="φ of sat(σ/φ) [rad/s]")
    observer_gain: float = Field(_PAPER["dp_dsigma"], gt=0, description="∂p/∂σ [1/s]")
    observer: bool = Field(True, description="disturbance observer on (u_n) or off (baseline)")
    feedforward: Literal["signed", "abs", "none"] = Field(
        "signed", description="eq. (36) term: −θ̈er (spec), −|θ̇er| (as printed) or none")
    controlled_angle: Literal["fictitious", "motor"] = Field(
        "fictitious", description="y: θt^f then θc^f (spec), or θm (eq. 27 literally)")
    force_source: Literal["estimate", "sensor"] = Field(
        "estimate", description="F in Blocks II/IV: Block III's F̂e or an ideal force sensor")
    learning_rate: float = Field(_PAPER["alpha"] / 1e-3, ge=0,
                                 description="α/T of eq. (24) [1/(N·m·s)] (α = 2e-4 per 1 ms)")
    initial_contact_ratio: float = Field(0.5, gt=0, lt=1, description="λ̂(0)")
    contact_ratio_min: float = Field(0.2, gt=0, lt=1, description="lower bound of λ̂")
    contact_ratio_max: float = Field(0.95, gt=0, lt=1, description="upper bound of λ̂")
    gain_bound: float = Field(0.0, ge=0, description="|K_P|,|K_I|,|K_D| ≤ bound (0: unbounded)")

    @model_validator(mode="after")
    def _consistent(self):
        lo, hi, l0 = self.contact_ratio_min, self.contact_ratio_max, self.initial_contact_ratio
        if not lo <= l0 <= hi:
            raise ValueError(f"initial_contact_ratio = {l0!r} must lie in [contact_ratio_min, "
                             f"contact_ratio_max] = [{lo!r}, {hi!r}]")
        if self.nominal.link_model != "lumped":
            raise ValueError(
                f"nominal.link_model = {self.nominal.link_model!r}: the controller's model "
                "(Block III's fictitious arm, eq. 27) is the lumped link; valid: 'lumped' "
                "(a beam can be the true plant, not the controller's model)")
        en, li = self.nominal.environment, self.nominal.link
        check_target_stiffness(self.desired_force, en.stiffness, lo, li.length,
                               self.impedance_angle, en.surface_angle)
        return self

    def parameter_vector(self, plant, settings) -> np.ndarray:
        cp = np.zeros(NCP)
        cp[:NP] = _nominal_array(self.nominal)
        T = settings.sample_time
        check_fictitious_arm(cp[:NP], self.contact_ratio_min, self.contact_ratio_max, T)
        cp[C_T] = T
        cp[C_K0], cp[C_K1] = self.k0, self.k1
        cp[C_ETA1], cp[C_ETA2], cp[C_ETA3] = self.eta1, self.eta2, self.eta3
        cp[C_KS], cp[C_KST], cp[C_PHI] = self.k_s, self.k_st, self.boundary_layer
        cp[C_DPDS] = self.observer_gain
        cp[C_USE_DO] = 1.0 if self.observer else 0.0
        cp[C_FF] = {"signed": FF_SIGNED, "abs": FF_ABS, "none": FF_NONE}[self.feedforward]
        cp[C_YMODE] = Y_FICTITIOUS if self.controlled_angle == "fictitious" else Y_MOTOR
        cp[C_FMODE] = F_ESTIMATE if self.force_source == "estimate" else F_SENSOR
        cp[C_FD], cp[C_THD] = self.desired_force, self.impedance_angle
        cp[C_ALPHA] = self.learning_rate * T
        cp[C_LMIN], cp[C_LMAX] = self.contact_ratio_min, self.contact_ratio_max
        cp[C_GBOUND] = self.gain_bound
        cp[C_KDR], cp[C_KMR] = self.damping_ratio, self.mass_ratio
        cp[C_KP0], cp[C_KI0], cp[C_KD0] = self.KP0, self.KI0, self.KD0
        cp[C_LAM0] = self.initial_contact_ratio
        cp[C_TRAJ:] = self.trajectory.vector()
        return cp

    def initial_state(self, plant, settings) -> np.ndarray:
        return np.zeros(NCS)

    @classmethod
    def preset_defaults(cls, preset: str) -> dict:
        """Table II through the preset's unit rule (for ``table1_si`` the per-degree rule is
        not applied, so F_d = 20/g N etc.)."""
        t = preset_table(preset)
        return {
            "desired_force": t["F_d"], "impedance_angle": t["theta_d"],
            "k0": t["k0"], "k1": t["k1"], "KP0": t["KP0"], "KI0": t["KI0"], "KD0": t["KD0"],
            "eta1": t["eta1"], "eta2": t["eta2"], "eta3": t["eta3"],
            "k_s": t["k_s"], "k_st": t["k_st"], "boundary_layer": t["phi"],
            "observer_gain": t["dp_dsigma"], "learning_rate": t["alpha"] / 1e-3,
        }

    @classmethod
    def design_model(cls, design: dict, given: dict) -> dict:
        """Block III's fictitious arm is the lumped link (eq. 27): the model of a plant of
        another link model (the beam, another package's) is the lumped link of the same
        length, tip mass and stiffness, unless ``[nominal]`` names a link model itself
        (then any other than the lumped is refused). The model's contact ratio is
        never read (λ̂ is estimated); a plant touching at its tip (λ = 1, beam only)
        leaves it at the default upper bound of λ̂ so the lumped model stays valid."""
        if not isinstance(design, dict):  # not a table: the scenario's check says so
            return design
        model = dict(design)
        if model.get("link_model", "lumped") != "lumped" and "link_model" not in given:
            model["link_model"] = "lumped"
        env = model.get("environment")
        if (model.get("link_model", "lumped") == "lumped" and isinstance(env, dict)
                and isinstance(env.get("contact_ratio"), (int, float))
                and env["contact_ratio"] >= 1.0):
            model["environment"] = {**env, "contact_ratio":
                                    cls.model_fields["contact_ratio_max"].default}
        return model

    @classmethod
    def for_plant(cls, plant: PlantParams, **params) -> APIDSMC:
        """The paper's controller designed on ``plant`` (its nominal model)."""
        return cls(nominal=plant, **params)

    @classmethod
    def paper(cls, nominal: PlantParams, **overrides) -> APIDSMC:
        """Table II through the per-degree rule (the defaults), with overrides."""
        return cls(nominal=nominal, **overrides)

