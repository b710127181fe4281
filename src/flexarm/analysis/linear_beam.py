"""Linear models of the distributed-mass beam link (the truth plant), free and in contact.

Within a mode the reduced beam (:mod:`flexarm.plant.beam_plant`: θm, θ̇m, modal coordinates
η_i, η̇_i and the surface deflection s) is linear — affine in θe — apart from the friction,
so A and B are written from its modal arrays (ω_i², damping d_i, hub coupling b_i, contact
shape φ_i(λl), tip shape φ_i(l)):

* θc = θm + Σ φc_i η_i / x_c,  F_e = k_e x_c (θc − θe) + v_e x_c θ̇c  (contact, x_c = λl)
* Γ₀ = x_c F_e + Σ b_i (−d_i η̇_i − ω_i² η_i − φc_i F_e)  (the torque on the hub)
* (J n² + J_eff) θ̈m = K n u − v n² θ̇m − Γ_F − Γ₀,  η̈_i = −d_i η̇_i − ω_i² η_i − φc_i F_e − b_i θ̈m
* ṡ = θ̇c in contact, −(k_e/v_e) s free (in contact s only mirrors θc − θe: a zero
  eigenvalue that feeds nothing back)

with the same friction assumption as :mod:`flexarm.analysis.linear` (a motor slipping one
way: viscous friction in A, Γ_F the second input; or held: θm the input). Checked against
finite differences of the beam's own right-hand side, the clamped modal frequencies (motor
held, free: ±i ω_i), and the lumped model's fundamental √(c/(m l²)) for a light beam.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..plant.beam_plant import tail
from ..plant.layout import (
    BA_B,
    BA_DAMP,
    BA_PHIC,
    BA_PHIT,
    BA_W2,
    NP,
    B_JEFF,
    B_NR,
    B_XC,
    P_J,
    P_K,
    P_KE,
    P_L,
    P_N,
    P_V,
    P_VE,
)
from ..plant.model import plant_vector

OUTPUTS = ("motor_angle", "tip_angle", "contact_angle", "contact_force")


def state_names(p: np.ndarray) -> tuple[str, ...]:
    r = int(p[NP + B_NR])
    return ("θm", "θ̇m", *(f"η{i + 1}" for i in range(r)), *(f"η̇{i + 1}" for i in range(r)),
            "s")


def beam_matrices(plant, contact: bool, motor: str = "slip"):
    """(A, B, C, D) of the beam link; states :func:`state_names`, inputs (u, Γ_F) when the
    motor slips (``motor="held"``: the states without θm, θ̇m, input θm), :data:`OUTPUTS`."""
    if plant.link_model != "beam":
        raise ParameterError(f"plant.link_model = {plant.link_model!r}: beam_matrices needs "
                             "the beam link ('beam'); flexarm.analysis.linear has the lumped")
    if motor not in ("slip", "held"):
        raise ParameterError(f"motor = {motor!r}: valid are 'slip' and 'held'")
    p = plant_vector(plant)
    r = int(p[NP + B_NR])
    n = 2 * r + 3
    w2, d, b, phic, phit = (tail(p, j) for j in (BA_W2, BA_DAMP, BA_B, BA_PHIC, BA_PHIT))
    xc, l = p[NP + B_XC], p[P_L]
    ke, ve = p[P_KE], p[P_VE]
    eta, deta, js = slice(2, 2 + r), slice(2 + r, 2 + 2 * r), 2 + 2 * r
    thc = np.zeros(n)  # θc and θ̇c as rows on the state
    thc[0] = 1.0
    thc[eta] = phic / xc
    dthc = np.zeros(n)
    dthc[1] = 1.0
    dthc[deta] = phic / xc
    fe = (ke * xc * thc + ve * xc * dthc) if contact else np.zeros(n)  # (4), affine in θe
    modal = np.zeros((r, n))  # −d η̇ − ω² η − φc F_e, row i
    modal[:, eta] = -np.diag(w2)
    modal[:, deta] -= np.diag(d)
    modal -= np.outer(phic, fe)
    g0 = xc * fe + b @ modal
    jt = p[P_J] * p[P_N] ** 2 + p[NP + B_JEFF]
    ddthm = -g0 / jt
    ddthm[1] -= p[P_V] * p[P_N] ** 2 / jt
    A = np.zeros((n, n))
    B = np.zeros((n, 2))
    A[0, 1] = 1.0
    A[1] = ddthm
    B[1] = (p[P_K] * p[P_N] / jt, -1.0 / jt)
    A[eta, deta] = np.eye(r)
    A[deta] = modal - np.outer(b, ddthm)
    B[deta] = -np.outer(b, B[1])
    if contact:
        A[js] = dthc
    else:
        A[js, js] = -ke / ve
    C = np.zeros((len(OUTPUTS), n))
    C[0, 0] = 1.0
    C[1, 0] = 1.0
    C[1, eta] = phit / l
    C[2] = thc
    C[3] = fe
    D = np.zeros((len(OUTPUTS), 2))
    if motor == "held":  # θm is the input, θ̈m = 0: the modal rows lose the hub coupling
        Ah = A.copy()
        Ah[deta] = modal
        keep = list(range(2, n))
        return Ah[np.ix_(keep, keep)], Ah[keep, :1], C[:, keep], C[:, :1]
    return A, B, C, D


def beam_model(plant, contact: bool, motor: str = "slip"):
    """The beam's mode as a python-control ``StateSpace`` with named signals."""
    import control

    A, B, C, D = beam_matrices(plant, contact, motor)
    names = state_names(plant_vector(plant))
    if motor == "held":
        names, inputs = names[2:], ["motor_angle"]
    else:
        inputs = ["voltage", "friction_torque"]
    return control.ss(A, B, C, D, states=list(names), inputs=inputs, outputs=list(OUTPUTS),
                      name=f"beam-{'contact' if contact else 'free'}-{motor}")
