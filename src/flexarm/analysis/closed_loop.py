"""The APIDSMC + DO loop linearised about the contact equilibrium (adaptive gains frozen).

Written from the equations of ``flexarm.control.apidsmc`` (spec §3–§5), not from its
compiled code, in **continuous time** (T → 0: the 1 ms sampling and hold are left out;
every forward-Euler integrator of the controller becomes an integrator). Assumptions,
each a linearisation of one nonlinearity of the loop:

* the true plant and the fictitious arm are both in contact (:mod:`.linear`, eqs. 12–13);
* the motor's Coulomb friction is left out (viscous v only; at rest the real motor sticks);
* K_P, K_I, K_D and λ̂ frozen (eqs. 24, 39 switched off), at the settled values of a run;
* sat(σ/φ) (eqs. 36, 37): ``sat="band"`` its slope in the band |σ| < φ, k_st sat(σ/φ) →
  (k_st/φ) σ (the exact linearisation at σ = 0); ``sat="outside"`` its describing-function
  gain for an oscillation |σ| ≫ φ, → 0. φ = 0.1°/s is small: the paper's loop rings with
  |σ| ~ 10–20 φ after impact, so "outside" is the one that matches the nonlinear runs
  (the check in tests/analysis/test_closed_loop.py);
* no voltage saturation; the reference θd at its final value (θ̇d = θ̈d = 0).

State X (12): the plant (θm, θ̇m, θt, θ̇t, θc), the fictitious arm (θt^f, θ̇t^f, θc^f)
driven by θm, θ̇m, the impedance filter (ε, ε̇) of eq. (20), E = ∫e_p, and d̂ of eq. (45).
The loop is affine: Ẋ = A X + f0; its equilibrium −A⁻¹ f0 presses with F_d when the nominal
model is the true plant (tests/analysis/test_closed_loop.py).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from .linear import OUTPUTS, contact_equilibrium, full_matrices

STATES = ("theta_m", "dtheta_m", "theta_t", "dtheta_t", "theta_c", "fict_theta_t",
          "fict_dtheta_t", "fict_theta_c", "eps", "deps", "E", "d_hat")
NS = len(STATES)
_I = {n: i for i, n in enumerate(STATES)}


def _unit(name: str) -> np.ndarray:
    r = np.zeros(NS + 1)  # linear part on X, then the constant
    r[_I[name]] = 1.0
    return r


def _const(value: float) -> np.ndarray:
    r = np.zeros(NS + 1)
    r[-1] = value
    return r


def _affine(plant, contact: bool):
    """(A, B, C, f0, c0) of the mode on (θm, θ̇m, θt, θ̇t, θc), with its affine terms (θe).

    Free: θc is carried as a decoupled dummy state (θ̇c = −θc/s), the static shape being
    an output only; :func:`active_states` leaves it out of the spectrum.
    """
    A, B, C, _ = full_matrices(plant, contact)
    if not contact:
        A, B, C = (np.pad(A, ((0, 1), (0, 1))), np.pad(B, ((0, 1), (0, 0))),
                   np.pad(C, ((0, 0), (0, 1))))
        A[4, 4] = -1.0
        return A, B, C, np.zeros(5), np.zeros(len(OUTPUTS))
    x0, _ = contact_equilibrium(plant, 0.0)  # at rest, touching, F_e = 0, u = 0
    y0 = np.array([x0[0], x0[2], x0[4], 0.0, 0.0])  # θm, θt, θc, F_e = Γ_l = 0
    return A, B, C, -A @ x0, y0 - C @ x0


def active_states(contact: bool) -> list[int]:
    """Indices of :data:`STATES` that are dynamic in the mode (free: no θc, θc^f)."""
    drop = () if contact else (_I["theta_c"], _I["fict_theta_c"])
    return [i for i in range(NS) if i not in drop]


def settled_gains(result) -> dict:
    """K_P, K_I, K_D and λ̂ at the end of an APIDSMC run (the values to freeze)."""
    return {k: float(np.asarray(result[k])[-1]) for k in ("K_P", "K_I", "K_D", "lambda_hat")}


def closed_loop_affine(plant, controller, *, K_P: float, K_I: float, K_D: float,
                       lambda_hat: float, contact: bool = True,
                       sat: str = "band") -> tuple[np.ndarray, np.ndarray]:
    """(A, f0) of Ẋ = A X + f0 on :data:`STATES` (SI); see the module docstring.

    ``contact=False``: both arms free, y = θt^f, F̂e = 0 (the loop before impact).
    """
    if sat not in ("band", "outside"):
        raise ParameterError(f"sat = {sat!r}: valid values are ['band', 'outside']")
    c = controller
    nom = c.nominal
    rows: dict[str, np.ndarray] = {}
    # ---- true plant (input u, no friction torque)
    Ap, Bp, Cp, fp, cp0 = _affine(plant, contact)
    plant_rows = [np.concatenate([Ap[i], np.zeros(NS - 5 + 1)]) for i in range(5)]
    # ---- fictitious arm: nominal model at λ̂, inputs θm, θ̇m of the plant (Block III)
    fict = nom.replace(environment=nom.environment.replace(contact_ratio=lambda_hat))
    Af, _, Cf, ff, cf0 = _affine(fict, contact)

    def fict_row(vec, const):  # a row of (θm, θ̇m, θt^f, θ̇t^f, θc^f) on X
        r = np.zeros(NS + 1)
        r[_I["theta_m"]], r[_I["dtheta_m"]] = vec[0], vec[1]
        r[_I["fict_theta_t"]:_I["fict_theta_c"] + 1] = vec[2:5]
        r[-1] = const
        return r

    y = _unit("fict_theta_c" if contact else "fict_theta_t")  # y: θc^f in contact, else θt^f
    dy = fict_row(Af[4], ff[4]) if contact else _unit("fict_dtheta_t")
    force = fict_row(Cf[OUTPUTS.index("contact_force")], cf0[OUTPUTS.index("contact_force")])
    rows["fict_theta_t"] = _unit("fict_dtheta_t")
    rows["fict_dtheta_t"] = fict_row(Af[3], ff[3])
    rows["fict_theta_c"] = fict_row(Af[4], ff[4])
    # ---- Block II: k_m ε̈ + k_d ε̇ + k_p ε = F̂e (20), k_p of (23) with λ̂
    en = nom.environment
    kel = en.stiffness * lambda_hat * nom.link.length
    kp = c.desired_force * kel / (kel * (c.impedance_angle - en.surface_angle) - c.desired_force)
    kd, km = c.damping_ratio * kp, c.mass_ratio * kp
    ddeps = (force - kd * _unit("deps") - kp * _unit("eps")) / km
    rows["eps"], rows["deps"] = _unit("deps"), ddeps
    thr = _const(c.impedance_angle) - _unit("eps")
    dthr, ddthr = -_unit("deps"), -ddeps
    # ---- Block IV (eqs. 27, 35–38, 43, 45), frozen gains
    e, de, E = thr - y, dthr - dy, _unit("E")
    dther = dthr + c.k1 * e + c.k0 * E
    sigma = dy - dther
    ddther = ddthr + c.k1 * de + c.k0 * e
    n, l = nom.motor.gear_ratio, nom.link.length
    inertia = nom.motor.inertia * n * n + nom.link.tip_mass * l * l
    a = -nom.motor.viscous_friction * n * n / inertia
    b = nom.motor.torque_constant * n / inertia
    z = -lambda_hat * l * force / inertia
    u_pid = (K_P * e + K_I * E + K_D * de) / b
    ff = {"signed": -ddther, "abs": None, "none": 0.0 * ddther}[c.feedforward]
    if ff is None:
        raise ParameterError("feedforward = 'abs' (−|θ̇er|) is not linear; use 'signed' or 'none'")
    k_sat = c.k_st / c.boundary_layer if sat == "band" else 0.0
    u_s = -(a * dy + z + ff + (c.k_s + k_sat) * sigma) / b
    if c.observer:
        e_hat = _unit("d_hat") + c.observer_gain * sigma
        u = u_pid + u_s - e_hat / b
        rows["d_hat"] = -c.observer_gain * (a * dy + b * u + z - ddther + e_hat)
    else:
        u = u_pid + u_s
        rows["d_hat"] = np.zeros(NS + 1)
    rows["E"] = e
    A = np.zeros((NS, NS))
    f0 = np.zeros(NS)
    for i in range(5):
        r = plant_rows[i] + Bp[i, 0] * u
        A[i], f0[i] = r[:NS], r[NS] + fp[i]
    for name, r in rows.items():
        A[_I[name]], f0[_I[name]] = r[:NS], r[NS]
    return A, f0


def closed_loop_equilibrium(A: np.ndarray, f0: np.ndarray) -> np.ndarray:
    return np.linalg.solve(A, -f0)


def closed_loop_eigenvalues(A: np.ndarray, contact: bool = True) -> np.ndarray:
    k = active_states(contact)
    return np.linalg.eigvals(A[np.ix_(k, k)])


def spectral_abscissa(A: np.ndarray, contact: bool = True) -> float:
    """max Re λ(A) over the active states [1/s]: the linearised loop is stable when < 0."""
    return float(np.max(closed_loop_eigenvalues(A, contact).real))
