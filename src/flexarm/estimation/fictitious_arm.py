"""Block III: the fictitious arm and contact-length estimation (eq. 24).

A copy of the link model with *nominal* parameters and the estimated contact
ratio λ̂, driven by the measured motor angle θm (linearly interpolated within
each sample). It yields θt^f, θc^f, θ̇c^f, the contact-force estimate F̂e and
the coupling torque Γ_l^f; eq. (24) moves λ̂ by α(Γ_l^f − Γ_l) each sample
while the fictitious arm is in contact.

Fictitious state ``f`` = (θt^f, θ̇t^f, θc^f, s^f, contact^f), s^f the surface
deflection as in :mod:`flexarm.plant.lumped`.
"""

from __future__ import annotations

import math

from .._jit import njit
from ..plant.layout import P_BILATERAL, P_C, P_KE, P_L, P_M, P_TAU, P_THE, P_VE
from ..plant.lumped import (
    contact_matrix_inverse,
    contact_stiff_rate,
    free_contact_rate,
    link_consts,
    link_contact_minv,
    link_free,
    link_outputs_k,
)

F_THT, F_DTHT, F_THC, F_S, F_CONTACT = range(5)
NF = 5
#: the fictitious arm keeps h·|fastest rate| below this
FICT_STEP_STIFFNESS = 0.25
FICT_MAX_SUBSTEPS = 64


@njit(cache=True)
def fict_matrix_inverse(pn, lam):
    """M⁻¹ of eq. (13) for the nominal link at λ̂."""
    return contact_matrix_inverse(pn[P_M], pn[P_L], pn[P_C], pn[P_TAU], pn[P_VE], lam)


@njit(cache=True, inline="always")
def fict_outputs(f, thm, dthm, pn, lam, mi):
    """(θ̈t^f, θ̇c^f, F̂e, Γ_l^f) for motor angle/rate (θm, θ̇m); mi = M⁻¹ at λ̂."""
    m = pn[P_M]
    l = pn[P_L]
    c = pn[P_C]
    tau = pn[P_TAU]
    if f[F_CONTACT] > 0.5:
        return link_contact_minv(thm, dthm, f[F_THT], f[F_DTHT], f[F_THC], m, l, c, tau,
                                 pn[P_KE], pn[P_VE], pn[P_THE], lam, mi[0], mi[1], mi[2], mi[3])
    ddtht, gl = link_free(thm, dthm, f[F_THT], f[F_DTHT], m, l, c, tau)
    return ddtht, free_contact_rate(thm, dthm, f[F_THT], f[F_DTHT], f[F_THC], lam, tau), 0.0, gl


@njit(cache=True, inline="always")
def _fict_deriv(f, thm, dthm, pn, lam, mi):
    ddtht, dthc, fe, gl = fict_outputs(f, thm, dthm, pn, lam, mi)
    if f[F_CONTACT] > 0.5:
        ds = dthc
    else:
        ds = -f[F_S] * pn[P_KE] / pn[P_VE]
    return f[F_DTHT], ddtht, dthc, ds


@njit(cache=True)
def _fict_rk4(f, thm0, dthm, h, pn, lam, mi, out):
    """RK4 step of the link-only system with θm(t) = thm0 + dthm·(t − t0)."""
    a1, b1, c1, d1 = _fict_deriv(f, thm0, dthm, pn, lam, mi)
    out[F_CONTACT] = f[F_CONTACT]
    out[F_THT] = f[F_THT] + 0.5 * h * a1
    out[F_DTHT] = f[F_DTHT] + 0.5 * h * b1
    out[F_THC] = f[F_THC] + 0.5 * h * c1
    out[F_S] = f[F_S] + 0.5 * h * d1
    a2, b2, c2, d2 = _fict_deriv(out, thm0 + 0.5 * h * dthm, dthm, pn, lam, mi)
    out[F_THT] = f[F_THT] + 0.5 * h * a2
    out[F_DTHT] = f[F_DTHT] + 0.5 * h * b2
    out[F_THC] = f[F_THC] + 0.5 * h * c2
    out[F_S] = f[F_S] + 0.5 * h * d2
    a3, b3, c3, d3 = _fict_deriv(out, thm0 + 0.5 * h * dthm, dthm, pn, lam, mi)
    out[F_THT] = f[F_THT] + h * a3
    out[F_DTHT] = f[F_DTHT] + h * b3
    out[F_THC] = f[F_THC] + h * c3
    out[F_S] = f[F_S] + h * d3
    a4, b4, c4, d4 = _fict_deriv(out, thm0 + h * dthm, dthm, pn, lam, mi)
    out[F_THT] = f[F_THT] + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    out[F_DTHT] = f[F_DTHT] + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    out[F_THC] = f[F_THC] + h / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    out[F_S] = f[F_S] + h / 6.0 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)


@njit(cache=True)
def _fict_event(f, thm, dthm, pn, lam, mi):
    """> 0 while the current mode holds: the gap (free) or F̂e (unilateral contact)."""
    if f[F_CONTACT] > 0.5:
        if pn[P_BILATERAL] != 0.0:
            return 1.0
        ddtht, dthc, fe, gl = fict_outputs(f, thm, dthm, pn, lam, mi)
        return fe
    return pn[P_THE] + f[F_S] - f[F_THC]


@njit(cache=True)
def _fict_switch(f, thm, pn, lam):
    if f[F_CONTACT] > 0.5:
        f[F_CONTACT] = 0.0
        if pn[P_TAU] == 0.0:
            f[F_THC] = thm + 0.5 * lam * (3.0 - lam) * (f[F_THT] - thm)
        f[F_S] = f[F_THC] - pn[P_THE]
    else:
        f[F_CONTACT] = 1.0
        f[F_S] = f[F_THC] - pn[P_THE]


@njit(cache=True)
def fict_substeps(pn, lam, T):
    rate = contact_stiff_rate(pn[P_M], pn[P_L], pn[P_C], pn[P_TAU], pn[P_KE], pn[P_VE], lam)
    n = int(math.ceil(T * rate / FICT_STEP_STIFFNESS))
    return min(max(n, 1), FICT_MAX_SUBSTEPS)


@njit(cache=True, inline="always")
def _fict_d(tht, dtht, thc, fs, contact, thm, dthm, C):
    """_fict_deriv on scalars: (θ̇t, θ̈t, θ̇c, ṡ) and F̂e."""
    ddtht, dthc, fe, gl = link_outputs_k(thm, dthm, tht, dtht, thc, contact, C)
    if contact:
        ds = dthc
    else:
        ds = -fs * C[16] / C[17]
    return dtht, ddtht, dthc, ds


@njit(cache=True, inline="always")
def _fict_rk4s(f0, f1, f2, f3, a1, b1, c1, d1, contact, thm0, dthm, h, C):
    """_fict_rk4 on scalars, its first stage (a1, b1, c1, d1) given."""
    hh = 0.5 * h
    thm_m = thm0 + hh * dthm
    a2, b2, c2, d2 = _fict_d(f0 + hh * a1, f1 + hh * b1, f2 + hh * c1, f3 + hh * d1,
                             contact, thm_m, dthm, C)
    a3, b3, c3, d3 = _fict_d(f0 + hh * a2, f1 + hh * b2, f2 + hh * c2, f3 + hh * d2,
                             contact, thm_m, dthm, C)
    a4, b4, c4, d4 = _fict_d(f0 + h * a3, f1 + h * b3, f2 + h * c3, f3 + h * d3,
                             contact, thm0 + h * dthm, dthm, C)
    h6 = h / 6.0
    return (f0 + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            f1 + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
            f2 + h6 * (c1 + 2.0 * c2 + 2.0 * c3 + c4),
            f3 + h6 * (d1 + 2.0 * d2 + 2.0 * d3 + d4))


@njit(cache=True)
def fict_advance(f, thm0, thm1, T, pn, lam, mi, nsub):
    """Advance the fictitious arm over one sample, θm going linearly thm0 → thm1.

    Contact start/separation are located by bisection on the step length.
    Returns the number of mode switches. ``nsub`` = :func:`fict_substeps` at λ̂ and
    ``mi`` = M⁻¹ at λ̂ (both cached by the caller while λ̂ holds). The state stays in
    local scalars; the event function at a step's start and the step's first RK4 stage
    share one evaluation of the link (the same numbers as :func:`_fict_event` and
    :func:`_fict_rk4`).
    """
    C = link_consts(pn[P_M], pn[P_L], pn[P_C], pn[P_TAU], pn[P_KE], pn[P_VE], pn[P_THE], lam,
                    mi[0], mi[1], mi[2], mi[3])
    the = pn[P_THE]
    bilateral = pn[P_BILATERAL]
    tau0 = pn[P_TAU] == 0.0
    dthm = (thm1 - thm0) / T
    h = T / nsub
    f0 = f[F_THT]
    f1 = f[F_DTHT]
    f2 = f[F_THC]
    f3 = f[F_S]
    contact = f[F_CONTACT] > 0.5
    switches = 0
    for j in range(nsub):
        done = 0.0
        for _ in range(8):  # at most a few switches per sub-step
            rem = h - done
            t_a = j * h + done
            thm_a = thm0 + dthm * t_a
            # first stage and g0 from one link evaluation at (f, θm(t_a))
            ddtht, dthc, fe, gl = link_outputs_k(thm_a, dthm, f0, f1, f2, contact, C)
            if contact:
                a1 = f1
                b1 = ddtht
                c1 = dthc
                d1 = dthc
                g0 = 1.0 if bilateral != 0.0 else fe
            else:
                a1 = f1
                b1 = ddtht
                c1 = dthc
                d1 = -f3 * C[16] / C[17]
                g0 = the + f3 - f2
            e0, e1, e2, e3 = _fict_rk4s(f0, f1, f2, f3, a1, b1, c1, d1, contact, thm_a, dthm,
                                        rem, C)
            if contact:
                if bilateral != 0.0:
                    g1 = 1.0
                else:
                    q0, q1, g1, q3 = link_outputs_k(thm_a + dthm * rem, dthm, e0, e1, e2,
                                                    contact, C)
            else:
                g1 = the + e3 - e2
            if not (g1 <= 0.0 and (g0 > 0.0 or g1 < -1e-10)):
                f0, f1, f2, f3 = e0, e1, e2, e3
                break
            lo = 0.0
            hi = rem
            if g0 > 0.0:
                for _ in range(60):
                    if hi - lo <= 1e-13:
                        break
                    tm = 0.5 * (lo + hi)
                    e0, e1, e2, e3 = _fict_rk4s(f0, f1, f2, f3, a1, b1, c1, d1, contact, thm_a,
                                                dthm, tm, C)
                    if contact:
                        if bilateral != 0.0:
                            gm = 1.0
                        else:
                            q0, q1, gm, q3 = link_outputs_k(thm_a + dthm * tm, dthm, e0, e1,
                                                            e2, contact, C)
                    else:
                        gm = the + e3 - e2
                    if gm > 0.0:
                        lo = tm
                    else:
                        hi = tm
            else:
                hi = 0.0
            if hi > 0.0:
                f0, f1, f2, f3 = _fict_rk4s(f0, f1, f2, f3, a1, b1, c1, d1, contact, thm_a,
                                            dthm, hi, C)
            # _fict_switch
            thm_s = thm_a + dthm * hi
            if contact:
                contact = False
                if tau0:
                    f2 = thm_s + C[15] * (f0 - thm_s)
                f3 = f2 - the
            else:
                contact = True
                f3 = f2 - the
            switches += 1
            done += hi
            if h - done <= 1e-15 * h:
                break
    f[F_THT] = f0
    f[F_DTHT] = f1
    f[F_THC] = f2
    f[F_S] = f3
    f[F_CONTACT] = 1.0 if contact else 0.0
    return switches


@njit(cache=True)
def update_contact_ratio(lam, alpha, gl_fict, gl_meas, lam_min, lam_max):
    """Eq. (24): λ̂ ← clip(λ̂ + α(Γ_l^f − Γ_l), λ_min, λ_max)."""
    lam = lam + alpha * (gl_fict - gl_meas)
    return min(max(lam, lam_min), lam_max)
