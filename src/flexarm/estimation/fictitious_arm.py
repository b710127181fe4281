"""Block III: the fictitious arm and contact-length estimation (eq. 24).

The fictitious arm is the lumped link model itself (:mod:`flexarm.plant.lumped`) with the
*nominal* parameters and the estimated contact ratio λ̂, its motor driven kinematically
by the measured motor angle θm (linearly interpolated within each sample): the same
hooks, integrated and event-located by the same :func:`flexarm.plant._advance.advance_c` as
the plant. It yields θt^f, θc^f, θ̇c^f, the contact-force estimate F̂e and the coupling
torque Γ_l^f; eq. (24) moves λ̂ by α(Γ_l^f − Γ_l) each sample while the fictitious arm is
in contact.

Fictitious state ``f`` = the lumped state (θm, θ̇m, θt^f, θ̇t^f, θc^f, s^f) then contact^f,
then two event counters.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import INLINE_IN_LANES, njit
from .._scalar import clip, max2, min2
from ..errors import ParameterError
from ..plant.lumped import consts_at, contact_matrix_inverse, contact_stiff_rate, link
from ..plant.layout import P_C, P_KE, P_L, P_M, P_TAU, P_VE
from ..plant._advance import advance_c

F_THM, F_DTHM, F_THT, F_DTHT, F_THC, F_S, F_CONTACT, F_NEV = range(8)
NF = 10  # F_NEV holds two counters (events, events beyond the log = all of them)
#: the fictitious arm keeps h·|fastest rate| below this
FICT_STEP_STIFFNESS = 0.25
FICT_MAX_SUBSTEPS = 64
#: h·|fastest rate| past which RK4 is unstable (its real-axis bound is 2.785): a nominal
#: model that even FICT_MAX_SUBSTEPS cannot bring below this is refused
FICT_STABLE_STEP = 2.5
#: more contact switches than this within one sample fail the controller (u = NaN)
FICT_MAX_SWITCHES = 64


@njit(cache=True, entry=True)  # from Python too
def fict_matrix_inverse(pn, lam):
    """M⁻¹ of eq. (13) for the nominal link at λ̂."""
    return contact_matrix_inverse(pn[P_M], pn[P_L], pn[P_C], pn[P_TAU], pn[P_VE], lam)


@njit(cache=True, inline=INLINE_IN_LANES)
def fict_consts(pn, lam, mi):
    """The lumped model's interval constants for the nominal link at λ̂ (M⁻¹ = mi), its
    motor kinematic."""
    return consts_at(pn, 0.0, lam, mi[0], mi[1], mi[2], mi[3], np.bool_(True))


@njit(cache=True, inline=INLINE_IN_LANES)
def fict_outputs(f, thm, dthm, C):
    """(θ̈t^f, θ̇c^f, F̂e, Γ_l^f) at motor angle/rate (θm, θ̇m)."""
    contact = 1 if f[F_CONTACT] > 0.5 else 0
    return link((thm, dthm, f[F_THT], f[F_DTHT], f[F_THC], f[F_S]), contact, C)


@njit(cache=True, entry=True)  # from Python too
def link_rate(pn):
    """≈ |fastest eigenvalue| of the nominal link itself, motor held [1/s]: the tip's
    ω = √(c/(m l²)) of eq. (14), plus its Kelvin–Voigt damping cτ/(m l²) and the shape's
    relaxation 1/τ when τ > 0 (a bound, ≥ every root of m l² s² + cτ s + c)."""
    ml2 = pn[P_M] * pn[P_L] * pn[P_L]
    tau = pn[P_TAU]
    rate = math.sqrt(pn[P_C] / ml2)
    if tau > 0.0:
        rate = max2(rate + pn[P_C] * tau / ml2, 1.0 / tau)
    return rate


@njit(cache=True)
def fict_substeps_needed(pn, lam, T, mi):
    """RK4 sub-steps that keep h·|fastest rate| ≤ FICT_STEP_STIFFNESS for the fictitious
    arm at λ̂ (uncapped): the contact's rate and the link's own, whichever is faster."""
    rate = max2(contact_stiff_rate(pn, lam, mi[2], mi[3]), link_rate(pn))
    return max2(int(math.ceil(T * rate / FICT_STEP_STIFFNESS)), 1)


@njit(cache=True)
def fict_substeps(pn, lam, T, mi):
    return min2(fict_substeps_needed(pn, lam, T, mi), FICT_MAX_SUBSTEPS)


@njit(cache=True, inline=INLINE_IN_LANES)
def fict_start(f, thm0, thm1, T):
    """The fictitious arm as the lumped model's (state, contact) at the start of a sample,
    its motor driven at the constant rate (thm1 − thm0)/T from thm0; its switch counters
    zeroed. Returns (x, contact, n_ev) — n_ev the counters' slots of f."""
    x = (thm0, (thm1 - thm0) / T, f[F_THT], f[F_DTHT], f[F_THC], f[F_S])
    contact = 1 if f[F_CONTACT] > 0.5 else 0
    n_ev = f[F_NEV:F_NEV + 2]
    n_ev[0] = 0.0
    n_ev[1] = 0.0
    return x, contact, n_ev


@njit(cache=True, inline=INLINE_IN_LANES)
def fict_store(f, x, contact):
    """The lumped model's (state, contact) back into the fictitious arm's slots of f."""
    for i in range(6):
        f[i] = x[i]
    f[F_CONTACT] = 1.0 if contact else 0.0


@njit(cache=True)
def fict_advance(f, thm0, thm1, T, C, nsub):
    """Advance the fictitious arm over one sample, θm going linearly thm0 → thm1.

    Returns the number of mode switches, or −1 past :data:`FICT_MAX_SWITCHES` (the
    arm chatters; the caller fails). The lockstep batch takes the same advance through
    its lanes (:func:`fict_start`, the plant's sub-step machinery, :func:`fict_store`).
    """
    x, contact, n_ev = fict_start(f, thm0, thm1, T)
    # the switches are only counted (no event log), in int64 like the plant's own counters
    # — advance_c is then compiled once, for the plant and this arm alike — in the memory
    # of the counters' slots (zeroed: 0.0 and int 0 have the same bits), no allocation
    count = n_ev.view(np.int64)
    none_t = f[0:0]
    x, contact, slip, aux, rc = advance_c(x, contact, np.int64(1), C, 0.0, T, nsub, none_t,
                                          count[0:0], none_t, count,
                                          np.int64(FICT_MAX_SWITCHES))
    kept, switches = count[0], count[1]  # with no log, every switch is counted in [1]
    n_ev[0] = kept
    n_ev[1] = switches
    fict_store(f, x, contact)
    return -1 if rc else int(switches)


@njit(cache=True)
def update_contact_ratio(lam, alpha, gl_fict, gl_meas, lam_min, lam_max):
    """Eq. (24): λ̂ ← clip(λ̂ + α(Γ_l^f − Γ_l), λ_min, λ_max)."""
    lam = lam + alpha * (gl_fict - gl_meas)
    return clip(lam, lam_min, lam_max)


# --------------------------------------------------------------------------- Python side
def check_fictitious_arm(pn: np.ndarray, lam_min: float, lam_max: float, T: float) -> None:
    """Refuse a nominal model whose fictitious arm the sample time cannot integrate.

    The arm takes at most :data:`FICT_MAX_SUBSTEPS` RK4 sub-steps per sample, fewer than
    its accuracy target asks for a very stiff model (it then runs less accurately); past
    h·|rate| = :data:`FICT_STABLE_STEP` even that many would go unstable within a few
    samples. Checked at both bounds of λ̂: a ParameterError naming the parameter to
    change and its valid range.
    """
    limit = FICT_MAX_SUBSTEPS * FICT_STABLE_STEP / T  # the fastest rate it can take [1/s]
    for lam in (lam_min, lam_max):
        mi = fict_matrix_inverse(pn, lam)
        link = link_rate(pn)
        contact = contact_stiff_rate(pn, lam, mi[2], mi[3])
        rate = max(link, contact)
        if rate <= limit:
            continue
        head = (f"controller: Block III's fictitious arm (the nominal link: the plant's unless "
                f"[nominal] sets it) is too stiff for "
                f"sim.sample_time = {T!r} s: its fastest rate ")
        tail = (f"even {FICT_MAX_SUBSTEPS} RK4 sub-steps per sample take it past h·rate = "
                f"{FICT_STABLE_STEP} (unstable)")
        if link >= contact:
            m_min = pn[P_M] * (link / limit) ** 2
            raise ParameterError(
                f"{head}√(c/(m l²)) = {link:.4g} 1/s, from nominal.link.tip_mass = "
                f"{float(pn[P_M])!r} kg: {tail}; valid range tip_mass ≳ {m_min:.3g} kg at "
                f"this stiffness (or a shorter sample time)")
        # which of eq. (12)'s terms makes θc fast: the link's 2c/l or the surface's k_e
        l3 = lam ** 3 * pn[P_L]
        by_link = abs(mi[2] * 2.0 * pn[P_C] / pn[P_L])
        by_surface = abs(mi[2] * 2.0 * pn[P_KE] * l3 + mi[3] * (3.0 - lam) * pn[P_KE] * l3)
        key, slot, unit = (("link.stiffness", P_C, "N m/rad") if by_link > by_surface
                           else ("environment.stiffness", P_KE, "N/m"))
        raise ParameterError(
            f"{head}{contact:.4g} 1/s in contact at λ̂ = {float(lam)!r}, mostly from "
            f"nominal.{key} = {float(pn[slot])!r} {unit}: {tail}; valid range about "
            f"{key.split('.')[-1]} ≲ {pn[slot] * limit / contact:.3g} {unit} "
            f"(or a shorter sample time)")
