"""Block II: target impedance, eqs. (20)–(23).

The filter k_m ε̈ + k_d ε̇ + k_p ε = F̂e for ε = θd − θr (eq. 20, driven by the
pressing force F_e — driving it by F_n = −F_e makes the force run away), with
k_p from eq. (23), k_d = k_p/3 and k_m = k_p/100 (Table II).
"""

from __future__ import annotations

from .._jit import INLINE_IN_LANES, njit
from ..errors import ParameterError


@njit(cache=True, inline=INLINE_IN_LANES)
def target_stiffness(force, ke, lam, l, theta_d, theta_e):
    """Eq. (23): k_p = F_d k_e λl / (k_e λl (θd − θe) − F_d) [N/rad]."""
    kel = ke * lam * l
    return force * kel / (kel * (theta_d - theta_e) - force)


def check_target_stiffness(force, ke, lam_min, l, theta_d, theta_e) -> None:
    """Eq. (23) needs k_e λl (θd − θe) > F_d for every λ̂ the estimator may reach."""
    margin = ke * lam_min * l * (theta_d - theta_e)
    if not margin > force:
        raise ParameterError(
            f"impedance: eq. (23) has no positive stiffness: "
            f"k_e·λ_min·l·(θd − θe) = {margin:.6g} N "
            f"must exceed desired_force = {force!r} N (λ_min = {lam_min!r}, θd = {theta_d!r} rad, "
            f"θe = {theta_e!r} rad); lower the force, raise θd or lower λ_min"
        )


@njit(cache=True, inline=INLINE_IN_LANES)
def impedance_accel(eps, deps, force, kp, kd_ratio, km_ratio):
    """ε̈ from eq. (20) with k_d = kd_ratio·k_p, k_m = km_ratio·k_p."""
    return (force - kd_ratio * kp * deps - kp * eps) / (km_ratio * kp)


@njit(cache=True, inline=INLINE_IN_LANES)
def impedance_advance(eps, deps, force, kp, kd_ratio, km_ratio, T, nsub):
    """Advance (ε, ε̇) over one sample with F̂e held (RK4, nsub sub-steps)."""
    h = T / nsub
    for _ in range(nsub):
        a1 = impedance_accel(eps, deps, force, kp, kd_ratio, km_ratio)
        e2 = eps + 0.5 * h * deps
        d2 = deps + 0.5 * h * a1
        a2 = impedance_accel(e2, d2, force, kp, kd_ratio, km_ratio)
        e3 = eps + 0.5 * h * d2
        d3 = deps + 0.5 * h * a2
        a3 = impedance_accel(e3, d3, force, kp, kd_ratio, km_ratio)
        e4 = eps + h * d3
        d4 = deps + h * a3
        a4 = impedance_accel(e4, d4, force, kp, kd_ratio, km_ratio)
        eps, deps = (eps + h / 6.0 * (deps + 2.0 * d2 + 2.0 * d3 + d4),
                     deps + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4))
    return eps, deps
