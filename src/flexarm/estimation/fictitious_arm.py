"""Block III: the fictitious arm and contact-length estimation (eq. 24).

The fictitious arm is the lumped link model itself (:mod:`flexarm.plant.lumped`) with the
*nominal* parameters and the estimated contact ratio λ̂, its motor driven kinematically
by the measured motor angle θm (linearly interpolated within each sample): the same
hooks, integrated and event-located by the same :func:`flexarm.sim._advance.advance_c` as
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
from ..plant.lumped import consts_at, contact_matrix_inverse, contact_stiff_rate, link
from ..plant.layout import P_C, P_L, P_M, P_TAU, P_VE
from ..sim._advance import advance_c

F_THM, F_DTHM, F_THT, F_DTHT, F_THC, F_S, F_CONTACT, F_NEV = range(8)
NF = 10  # F_NEV holds two counters (events, events beyond the log = all of them)
#: the fictitious arm keeps h·|fastest rate| below this
FICT_STEP_STIFFNESS = 0.25
FICT_MAX_SUBSTEPS = 64
#: more contact switches than this within one sample fail the controller (u = NaN)
FICT_MAX_SWITCHES = 64


@njit(cache=True)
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


@njit(cache=True)
def fict_substeps(pn, lam, T, mi):
    rate = contact_stiff_rate(pn, lam, mi[2], mi[3])
    n = int(math.ceil(T * rate / FICT_STEP_STIFFNESS))
    return min(max(n, 1), FICT_MAX_SUBSTEPS)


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
    none = f[0:0]  # no event log: the switches are only counted
    # np.int64, not literals: advance_c is compiled once for the run and the lockstep batch
    x, contact, slip, aux, rc = advance_c(x, contact, np.int64(1), C, 0.0, T, nsub, none, none,
                                          none, n_ev, np.int64(FICT_MAX_SWITCHES))
    fict_store(f, x, contact)
    return -1 if rc else int(n_ev[1])


@njit(cache=True)
def update_contact_ratio(lam, alpha, gl_fict, gl_meas, lam_min, lam_max):
    """Eq. (24): λ̂ ← clip(λ̂ + α(Γ_l^f − Γ_l), λ_min, λ_max)."""
    lam = lam + alpha * (gl_fict - gl_meas)
    return min(max(lam, lam_min), lam_max)
