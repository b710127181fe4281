"""Linear models of the lumped link (Block I), free and in contact, as python-control systems.

Within a mode the lumped plant is **linear** (affine: the surface angle θe is a constant)
apart from the friction, so the models here are written analytically from the paper's
equations, not linearised numerically:

* motor (18):  J n² θ̈m = K n u − v n² θ̇m − Γ_F − Γ_l
* free (14):   m l² θ̈t = Γ_l = c[(θm − θt) + τ(θ̇m − θ̇t)],  F_e = 0
* contact (12)–(13): M·(θ̈t, θ̇c) = N, with F_e of (4) and Γ_l = m l² θ̈t + λl F_e of (5)

(τ: the optional Kelvin–Voigt time constant, 0 by default; spec §2.)

Friction assumption. The Coulomb torque Γ_F = Γ_c·sign(θ̇m) is constant while the motor
slips in one direction, so with ``motor="slip"`` the model holds exactly for a motor
slipping one way, viscous friction v in A and Γ_F as the second input
``friction_torque`` (load side, N·m; Γ_c·slip in the nonlinear plant). With
``motor="held"`` the motor is stuck (θ̇m = 0; stiction, or a motor held by a stiff
position loop): the states are the link's only and the input is the held motor angle.
Neither covers the switches between the two, nor the saturation of u or the contact
switching: those are the plant's only nonlinearities.

States (SI): motor "slip" free (θm, θ̇m, θt, θ̇t); contact adds θc. "held": (θt, θ̇t)
free, (θt, θ̇t, θc) contact. The systems are in deviations from an operating point (the
affine term of θe drops out); :func:`contact_equilibrium` gives the one of a pressing
force. Outputs: θm, θt, θc (free: the static shape θm + λ(3−λ)/2·(θt − θm)), F_e, Γ_l.

Checks (tests/analysis/test_linear.py): A, B against finite differences of
``flexarm.plant.model.rhs``; eigenvalues against the roots of det Z(s) of the same
equations in Laplace form (:func:`characteristic_polynomial`), and the free link with the
motor held against ±i√(c/(m l²)); step responses against the nonlinear simulation.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import polynomial as P

from ..errors import ParameterError

OUTPUTS = ("theta_m", "theta_t", "theta_c", "contact_force", "coupling_torque")
MOTORS = ("slip", "held")


def _coefficients(plant):
    if plant.link_model != "lumped":
        raise ParameterError(f"linear models: link_model = {plant.link_model!r}; only the "
                             "lumped link is modelled here (the beam is not yet)")
    mo, li, en = plant.motor, plant.link, plant.environment
    lam = en.contact_ratio
    return {"J": mo.inertia * mo.gear_ratio**2, "v": mo.viscous_friction * mo.gear_ratio**2,
            "Kn": mo.torque_constant * mo.gear_ratio, "m": li.tip_mass, "l": li.length,
            "c": li.stiffness, "tau": li.damping_time, "ke": en.stiffness, "ve": en.damping,
            "lam": lam, "the": en.surface_angle}


def _check_motor(motor):
    if motor not in MOTORS:
        raise ParameterError(f"motor = {motor!r}: valid values are {list(MOTORS)}")


def state_names(contact: bool, motor: str = "slip") -> tuple[str, ...]:
    _check_motor(motor)
    link = ("theta_t", "dtheta_t") + (("theta_c",) if contact else ())
    return (("theta_m", "dtheta_m") if motor == "slip" else ()) + link


def input_names(motor: str = "slip") -> tuple[str, ...]:
    _check_motor(motor)
    return ("u", "friction_torque") if motor == "slip" else ("theta_m",)


def full_matrices(plant, contact: bool):
    """(A, B, C, D) on the states (θm, θ̇m, θt, θ̇t[, θc]), inputs (u, Γ_F), :data:`OUTPUTS`."""
    k = _coefficients(plant)
    m, l, c, tau, lam = k["m"], k["l"], k["c"], k["tau"], k["lam"]
    ml2 = m * l * l
    nx = 5 if contact else 4
    A = np.zeros((nx, nx))
    B = np.zeros((nx, 2))
    C = np.zeros((len(OUTPUTS), nx))
    if contact:
        l3 = lam**3 * l
        k2 = 2.0 * c / l
        M = np.array([[m * l * lam * (3 - lam), 2 * k["ve"] * l3 + k2 * tau],
                      [2 * m * l, (3 - lam) * k["ve"] * l3]])  # (13)
        # N of (13) on (θm, θ̇m, θt, θ̇t, θc), Kelvin–Voigt δ → δ + τ δ̇
        Nx = np.array([[k2, k2 * tau, 0.0, 0.0, -k2 - 2 * k["ke"] * l3],
                       [k2, k2 * tau, -k2, -k2 * tau, -(3 - lam) * k["ke"] * l3]])
        G = np.linalg.solve(M, Nx)  # rows: θ̈t, θ̇c  (12)
        fe = k["ke"] * lam * l * np.eye(nx)[4] + k["ve"] * lam * l * G[1]  # (4)
        gl = ml2 * G[0] + lam * l * fe  # (5)
        A[3] = G[0]
        A[4] = G[1]
        C[2, 4] = 1.0
        C[3] = fe
    else:
        gl = c * np.array([1.0, tau, -1.0, -tau])  # (14)
        A[3] = gl / ml2
        s = 0.5 * lam * (3 - lam)  # static cantilever shape at λl (spec §2)
        C[2, 0], C[2, 2] = 1 - s, s
    A[0, 1] = 1.0
    A[2, 3] = 1.0
    A[1] = -gl / k["J"]  # (18)
    A[1, 1] -= k["v"] / k["J"]
    B[1] = (k["Kn"] / k["J"], -1.0 / k["J"])
    C[0, 0] = 1.0
    C[1, 2] = 1.0
    C[4] = gl
    return A, B, C, np.zeros((len(OUTPUTS), 2))


def linear_matrices(plant, contact: bool, motor: str = "slip"):
    """(A, B, C, D) of the mode; see :func:`state_names`, :func:`input_names`, :data:`OUTPUTS`."""
    _check_motor(motor)
    A, B, C, D = full_matrices(plant, contact)
    if motor == "slip":
        return A, B, C, D
    keep = list(range(2, A.shape[0]))  # θm held: drop (θm, θ̇m), θm becomes the input
    return (A[np.ix_(keep, keep)], A[keep, :1], C[:, keep], C[:, :1])


def linear_model(plant, contact: bool, motor: str = "slip"):
    """The mode as a python-control ``StateSpace`` with named states, inputs and outputs."""
    try:
        import control
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError("flexarm.analysis.linear needs python-control: "
                          "pip install 'flexarm[linear]'") from exc
    A, B, C, D = linear_matrices(plant, contact, motor)
    mode = "contact" if contact else "free"
    return control.ss(A, B, C, D, states=list(state_names(contact, motor)),
                      inputs=list(input_names(motor)), outputs=list(OUTPUTS),
                      name=f"lumped-{mode}-{motor}")


def contact_equilibrium(plant, force: float) -> tuple[np.ndarray, float]:
    """(x*, u*) at rest in contact pressing with F_e = force [N], no friction torque.

    x* on (θm, θ̇m, θt, θ̇t, θc); from N = 0 of (13) and K n u* = Γ_l = λl F_e of (5), (18).
    """
    k = _coefficients(plant)
    lam, l, c = k["lam"], k["l"], k["c"]
    thc = k["the"] + force / (k["ke"] * lam * l)  # (4) at rest
    dc = k["ke"] * lam**3 * l * (thc - k["the"])
    thm = thc + 2.0 * dc * l / (2.0 * c)  # N1 = 0
    tht = thm - (3 - lam) * dc * l / (2.0 * c)  # N2 = 0
    return np.array([thm, 0.0, tht, 0.0, thc]), lam * l * force / k["Kn"]


def characteristic_polynomial(plant, contact: bool, motor: str = "slip") -> np.ndarray:
    """det Z(s) of the mode's equations in Laplace form, monic, coefficients low → high.

    Z(s) q = 0 for q = (θm, θt[, θc]) (θm dropped when held), written directly from eqs.
    (9), (11), (4), (5), (14), (18) with c → c(1 + τs); independent of M⁻¹ and of A.
    """
    _check_motor(motor)
    k = _coefficients(plant)
    m, l, lam = k["m"], k["l"], k["lam"]
    beam = (k["c"], k["c"] * k["tau"])  # c(1 + τs)
    motor_row = (0.0, k["v"], k["J"])  # J n² s² + v n² s
    if contact:
        l3 = lam**3 * l
        k2 = P.polymul((2.0 / l,), beam)
        env = (k["ke"], k["ve"])  # k_e + v_e s
        Z = [[motor_row, (0.0, 0.0, m * l * l), P.polymul((lam**2 * l**2,), env)],  # (18), (5)
             [P.polymul((-1.0,), k2), (0.0, 0.0, m * l * lam * (3 - lam)),  # (9)
              P.polyadd(P.polymul((2 * l3,), env), k2)],
             [P.polymul((-1.0,), k2), P.polyadd((0.0, 0.0, 2 * m * l), k2),  # (11)
              P.polymul(((3 - lam) * l3,), env)]]
    else:
        Z = [[P.polyadd(motor_row, beam), P.polymul((-1.0,), beam)],  # (18), (14)
             [P.polymul((-1.0,), beam), P.polyadd((0.0, 0.0, m * l * l), beam)]]
    if motor == "held":
        Z = [row[1:] for row in Z[1:]]
    d = _det(Z)
    d = np.trim_zeros(np.asarray(d, dtype=float), "b")
    return d / d[-1]


def _det(Z):
    if len(Z) == 1:
        return Z[0][0]
    total = (0.0,)
    for j, entry in enumerate(Z[0]):
        minor = [row[:j] + row[j + 1:] for row in Z[1:]]
        term = P.polymul(entry, _det(minor))
        total = P.polyadd(total, term) if j % 2 == 0 else P.polysub(total, term)
    return total


def free_link_frequency(plant) -> float:
    """√(c/(m l²)) [rad/s]: the free link's natural frequency with the motor held."""
    li = plant.link
    return math.sqrt(li.stiffness / (li.tip_mass * li.length**2))


def eigen_relative_error(A: np.ndarray, coefficients: np.ndarray) -> float:
    """max over the roots r of the polynomial of min |eig(A) − r| / max(|r|, 1)."""
    eig = np.linalg.eigvals(A)
    roots = P.polyroots(coefficients)
    if roots.size != eig.size:
        raise ParameterError(f"{roots.size} roots against {eig.size} eigenvalues")
    return float(max(np.min(np.abs(eig - r)) / max(abs(r), 1.0) for r in roots))


# --------------------------------------------------------------------------- Bode
#: the transfer paths of :func:`bode_data`: (label, contact, output)
BODE_PATHS = (("u → θt, free", False, "theta_t"), ("u → θt, contact", True, "theta_t"),
              ("u → F_e, contact", True, "contact_force"))


def bode_data(plant, omega: np.ndarray | None = None) -> dict:
    """{label: (ω [rad/s], |G|, phase [rad])} from the voltage u of the slipping-motor models."""
    omega = np.logspace(-1, 4, 600) if omega is None else np.asarray(omega, dtype=float)
    out = {}
    for label, contact, name in BODE_PATHS:
        sys = linear_model(plant, contact)
        g = sys[OUTPUTS.index(name), 0].frequency_response(omega)
        phase = np.unwrap(np.asarray(g.phase).ravel())
        out[label] = (omega, np.asarray(g.magnitude).ravel(), phase)
    return out


def bode_figure(plant, omega: np.ndarray | None = None):
    """Bode plot: voltage to tip angle (free, contact) and to contact force (contact)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    (ax_a, ax_f), (ph_a, ph_f) = fig.subplots(2, 2, sharex=True)
    for label, (w, mag, ph) in bode_data(plant, omega).items():
        mag_ax, ph_ax = (ax_f, ph_f) if "F_e" in label else (ax_a, ph_a)
        unit = "N/V" if "F_e" in label else "rad/V"
        mag_ax.loglog(w, mag, label=f"{label} [{unit}]")
        ph_ax.semilogx(w, np.degrees(ph), label=label)
    wn = free_link_frequency(plant)
    for ax in (ax_a, ax_f, ph_a, ph_f):
        ax.axvline(wn, color="0.7", ls=":", lw=0.8)
        ax.grid(True, which="both", alpha=0.3)
    ax_a.set_title(f"tip angle (dotted: √(c/(m l²)) = {wn:.3g} rad/s)", fontsize=9)
    ax_f.set_title(f"contact force, λ = {plant.environment.contact_ratio:g}", fontsize=9)
    ax_a.set_ylabel("|G|")
    ph_a.set_ylabel("phase [deg]")
    for ax in (ph_a, ph_f):
        ax.set_xlabel("ω [rad/s]")
    ax_a.legend(fontsize=8)
    ax_f.legend(fontsize=8)
    return fig


# --------------------------------------------------------------------------- step vs nonlinear
class _HeldSteps:
    """Open-loop voltage u0, plus du from t_step on (a Python controller for ``simulate``)."""

    def __init__(self, u0: float, du: float, t_step: float):
        self.u0, self.du, self.t_step = u0, du, t_step

    def step(self, k, t, y):
        return self.u0 + (self.du if t >= self.t_step - 1e-9 else 0.0)


def step_comparison(plant, *, contact: bool, u0: float, du: float, t_step: float,
                    duration: float, sample_time: float = 1e-3, initial=None) -> dict:
    """The nonlinear plant's response to a voltage step du at t_step, against the linear one.

    Two open-loop runs from ``initial`` (an :class:`~flexarm.params.InitialState`; default
    rest at 0) (held u0; u0 then u0 + du from t_step) of
    ``flexarm.sim.engine.simulate``; their difference after t_step is the nonlinear
    response to du, which the linear model of the mode (slipping motor) predicts
    from t_step on, whether or not the first run has settled. Valid while the runs stay in
    one mode after t_step (no contact switch; with Γ_c > 0 no stop or stick):
    ``modes_constant`` says whether they did. Returns the traces and, per output
    (θt, F_e), max |nonlinear − linear| / max |linear|.
    """
    import control

    from ..params import SimSettings  # deferred: pydantic
    from ..sim.engine import simulate  # deferred: numba

    settings = SimSettings(sample_time=sample_time, duration=duration)
    runs = [simulate(plant, _HeldSteps(u0, d, t_step), settings, initial=initial,
                     method="python", raise_on_failure=True) for d in (0.0, du)]
    t = runs[0].t
    after = t >= t_step - 1e-9
    sys = linear_model(plant, contact)
    tl = t[after] - t[after][0]
    lin = control.forced_response(sys, tl, np.vstack([np.full(tl.size, du), np.zeros(tl.size)]))
    friction = plant.friction.coulomb_torque > 0  # without it the slip sign does not matter
    out = {"t": t[after], "modes_constant": True}
    for r in runs:
        c = np.asarray(r["contact"])[after]
        s = np.asarray(r["slip"])[after]
        if np.any(c != float(contact)) or (friction and (np.any(s != s[0]) or s[0] == 0)):
            out["modes_constant"] = False
    for name in ("tip_angle", "contact_force"):
        key = "theta_t" if name == "tip_angle" else "contact_force"
        nl = np.asarray(runs[1][name])[after] - np.asarray(runs[0][name])[after]
        li = np.asarray(lin.outputs[OUTPUTS.index(key)])
        out[f"{name}_nonlinear"], out[f"{name}_linear"] = nl, li
        scale = np.max(np.abs(li))
        out[f"{name}_rel_error"] = float(np.max(np.abs(nl - li)) / scale) if scale > 0 else (
            float(np.max(np.abs(nl))))
    return out
