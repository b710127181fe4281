"""The paper's §4: stability conditions and ultimate bounds (eqs. 48–53) against a run.

The paper's Lyapunov argument (eqs. 49–51) needs

* **k_s − ½ > 0** (``k_s_condition``) and
* **∂p/∂σ − 1 > 0** (``observer_condition``),

and then states the ultimate bounds

* |ẽ| ≤ γ = μ / √(2(∂p/∂σ − 1))                          (52)
* |σ| ≤ (γ + √(γ² + 4 k_s μ γ)) / (2 k_s)                  (53)

with μ a bound on |ė| (eq. 48). This module evaluates both conditions with the numbers,
measures μ from a run and puts the simulated sup |ẽ| and sup |σ| beside the bounds. The
formulas are evaluated as printed; their derivation from (51) is not re-proved here (the
conditions mix units — k_s and ∂p/∂σ are in 1/s, ½ and 1 are numbers — so, like the
paper, we read them in SI: 1/s).

The lumped disturbance e and its estimate ê, from a run
-------------------------------------------------------
Notation (``flexarm.control.apidsmc``): y the controlled angle (θt^f free, θc^f in contact),
σ = ẏ − θ̇er, θ̇er = θ̇r + k1 e_p + k0 E, θ̈er = θ̈r + k1 ė_p + k0 e_p, with e_p = θr − y the
*tracking* error (the result's ``error``; not the disturbance e), a, b, z of eq. (27) from
the controller's nominal plant and λ̂, F̂e, and u the applied (saturated) voltage.

The disturbance e (eq. 28) is whatever the nominal model (27) misses:

    ÿ = a ẏ + b u + z + e     ⇔     e = σ̇ + θ̈er − a ẏ − b u − z

and the observer (43)–(45) gives ê̇ = (∂p/∂σ)(e − ê) (eq. 46). Discretely, with the
controller's forward-Euler update of d̂ and ê_k = d̂_k + (∂p/∂σ) σ_k, this is exactly

    ê_{k+1} = ê_k + T (∂p/∂σ) (e_k − ê_k),  e_k = (σ_{k+1} − σ_k)/T + θ̈er_k − a ẏ_k − b u_k − z_k

so with the observer on e is read **exactly** from the logged ê
(:func:`disturbance_from_observer`): e_k = ê_k + (ê_{k+1} − ê_k)/(T ∂p/∂σ). Without it
(ê ≡ 0) e is rebuilt from the model equation (:func:`disturbance_from_model`), with θ̈r
taken as the forward difference of the logged θ̇r (θ̈r is not logged; O(T) error). The
two agree (tests/analysis/test_stability.py). Then ẽ_k = e_k − ê_k and
ė_k = (e_{k+1} − e_k)/T.

The window
----------
Impact and the first rebounds make e jump (so ė ~ jump/T); the bounds are *ultimate*
bounds, so μ = max |ė|, sup |ẽ| and sup |σ| are all taken over the same window
t_start ≤ t_k ≤ t_end, by default from the scenario's t_p (start of the force window of
eq. 54, 4.5 s in the paper's scenarios) to the end of the run. Inside it the Coulomb
friction still switches (stop/break-away events), and each switch is a jump of e — μ is
then set by those jumps and grows as 1/T; that is what (48) means for this disturbance.

Units: e, ẽ, ê in rad/s², ė and μ in rad/s³, σ in rad/s (SI); γ carries ẽ's unit only
when ∂p/∂σ is read as a number.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import ParameterError


def paper_bounds(k_s: float, observer_gain: float, mu: float) -> tuple[float, float]:
    """(γ, σ bound) of eqs. (52)–(53); NaN where the formula has no real value.

    γ needs ∂p/∂σ > 1 (eq. 52); the σ bound needs k_s > 0 and a finite γ (eq. 53).
    """
    if not (math.isfinite(mu) and mu >= 0):
        raise ParameterError(f"mu = {mu!r}: must be a finite number ≥ 0 (eq. 48)")
    margin = observer_gain - 1.0
    gamma = mu / math.sqrt(2.0 * margin) if margin > 0 else math.nan  # (52)
    if k_s > 0 and math.isfinite(gamma):
        sigma_bound = (gamma + math.sqrt(gamma**2 + 4.0 * k_s * mu * gamma)) / (2.0 * k_s)  # (53)
    else:
        sigma_bound = math.nan
    return gamma, sigma_bound


def _nominal_coefficients(controller):
    """(a, b, inertia) of eq. (27) from the controller's nominal plant."""
    nom = controller.nominal
    n = nom.motor.gear_ratio
    l = nom.link.length
    inertia = nom.motor.inertia * n * n + nom.link.tip_mass * l * l
    a = -nom.motor.viscous_friction * n * n / inertia
    b = nom.motor.torque_constant * n / inertia
    return a, b, inertia


def disturbance_from_observer(result) -> np.ndarray:
    """e_k = ê_k + (ê_{k+1} − ê_k)/(T ∂p/∂σ), k = 0 … N−2 (exact; observer on only)."""
    c = result.controller
    if not getattr(c, "observer", False):
        raise ParameterError("disturbance_from_observer: the run's controller has the "
                             "observer off (ê ≡ 0); use disturbance_from_model")
    T = result.settings.sample_time
    eh = np.asarray(result["e_hat"], dtype=float)
    return eh[:-1] + np.diff(eh) / (T * c.observer_gain)


def disturbance_from_model(result) -> np.ndarray:
    """e_k = (σ_{k+1} − σ_k)/T + θ̈er_k − a ẏ_k − b u_k − z_k, k = 0 … N−2 (eqs. 27–28).

    θ̈r_k is the forward difference of the logged θ̇r (O(T)); u is the applied voltage.
    """
    c = result.controller
    T = result.settings.sample_time
    a, b, inertia = _nominal_coefficients(c)
    l = c.nominal.link.length
    sig = np.asarray(result["sigma"], dtype=float)
    ep = np.asarray(result["error"], dtype=float)
    E = np.asarray(result["error_integral"], dtype=float)
    dthr = np.asarray(result["theta_ref_rate"], dtype=float)
    dther = dthr + c.k1 * ep + c.k0 * E
    dy = sig + dther
    dep = dthr - dy
    ddthr = np.diff(dthr) / T
    ddther = ddthr + c.k1 * dep[:-1] + c.k0 * ep[:-1]
    z = -np.asarray(result["lambda_hat"]) * l * np.asarray(result["force_estimate"]) / inertia
    u = np.asarray(result["applied_voltage"], dtype=float)
    return np.diff(sig) / T + ddther - a * dy[:-1] - b * u[:-1] - z[:-1]


def lumped_disturbance(result) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """(t, e, ê, source) on t_k, k = 0 … N−2; see the module docstring for the definition."""
    if getattr(result.controller, "observer", None) is None:
        raise ParameterError("stability: the run's controller is not the APIDSMC (no σ, ê)")
    every = getattr(result.settings, "log_every", 1)
    if every > 1:  # differences over one sample need every sample
        raise ParameterError(f"stability: the trace keeps every {every}-th sample "
                             "(sim.log_every); the disturbance needs every sample: "
                             "sim.log_every = 1")
    if result.controller.observer:
        e, source = disturbance_from_observer(result), "observer"
        e_hat = np.asarray(result["e_hat"], dtype=float)[:-1]
    else:
        e, source = disturbance_from_model(result), "model"
        e_hat = np.zeros_like(e)
    return np.asarray(result.t, dtype=float)[:-1], e, e_hat, source


@dataclass(frozen=True)
class StabilityReport:
    """The §4 conditions and bounds of one run, beside the simulated sups (SI units).

    k_s_condition : k_s − ½ > 0 holds;   k_s_margin = k_s − ½ [1/s]
    observer_condition : ∂p/∂σ − 1 > 0 holds;   observer_margin = ∂p/∂σ − 1 [1/s]
    mu : max |ė| over the window (eq. 48) [rad/s³]
    gamma : eq. (52), the bound on |ẽ| (NaN if the observer condition fails)
    sigma_bound : eq. (53), the bound on |σ| [rad/s] (NaN if it has no value)
    sup_e_tilde, sup_sigma : max |ẽ| [rad/s²], max |σ| [rad/s] over the same window
    e_tilde_bound_holds, sigma_bound_holds : the simulated sup is within the bound
    window_start, window_end : the window [s]; e_source : "observer" or "model"
    """

    scenario: str
    status: str
    k_s: float
    observer_gain: float
    k_s_margin: float
    observer_margin: float
    k_s_condition: bool
    observer_condition: bool
    mu: float
    gamma: float
    sigma_bound: float
    sup_e_tilde: float
    sup_sigma: float
    e_tilde_bound_holds: bool
    sigma_bound_holds: bool
    window_start: float
    window_end: float
    e_source: str

    def to_dict(self) -> dict:
        """JSON-ready: NaN becomes None."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def stability_report(result, *, t_start: float, t_end: float | None = None,
                     name: str = "") -> tuple[StabilityReport, dict]:
    """The §4 report of an APIDSMC run and the traces behind it.

    Returns (report, traces) with traces = {"t", "e", "e_hat", "e_tilde", "sigma", "window"}
    (t_k, k = 0 … N−2; ``window`` a boolean mask).
    """
    t, e, e_hat, source = lumped_disturbance(result)
    if t.size < 3:
        raise ParameterError("stability: the run has fewer than 4 samples")
    t_end = float(t[-1]) if t_end is None else float(t_end)
    T = result.settings.sample_time
    w = (t >= t_start - 1e-6 * T) & (t <= t_end + 1e-6 * T)
    if w[:-1].sum() < 1:
        raise ParameterError(
            f"stability: window [{t_start!r}, {t_end!r}] s holds no sample pair of the run "
            f"(logged {t[0]:.4g}–{t[-1]:.4g} s, status {result.status}); choose t_start "
            "inside the run")
    e_tilde = e - e_hat
    sigma = np.asarray(result["sigma"], dtype=float)[:-1]
    edot = np.diff(e) / T
    mu = float(np.max(np.abs(edot[w[:-1]])))
    c = result.controller
    gamma, sigma_bound = paper_bounds(c.k_s, c.observer_gain, mu)
    sup_et = float(np.max(np.abs(e_tilde[w])))
    sup_sig = float(np.max(np.abs(sigma[w])))
    report = StabilityReport(
        scenario=name, status=result.status, k_s=c.k_s, observer_gain=c.observer_gain,
        k_s_margin=c.k_s - 0.5, observer_margin=c.observer_gain - 1.0,
        k_s_condition=bool(c.k_s - 0.5 > 0), observer_condition=bool(c.observer_gain - 1.0 > 0),
        mu=mu, gamma=gamma, sigma_bound=sigma_bound, sup_e_tilde=sup_et, sup_sigma=sup_sig,
        e_tilde_bound_holds=bool(sup_et <= gamma), sigma_bound_holds=bool(sup_sig <= sigma_bound),
        window_start=float(t_start), window_end=t_end, e_source=source)
    traces = {"t": t, "e": e, "e_hat": e_hat, "e_tilde": e_tilde, "sigma": sigma, "window": w}
    return report, traces


def scenario_stability(s, *, t_start: float | None = None, result=None):
    """Run scenario ``s`` (unless ``result`` is given) and report; t_start defaults to t_p."""
    if result is None:
        from ..sim.run import run_scenario  # deferred: numba

        result = run_scenario(s)
    start = s.metrics.t_p if t_start is None else t_start
    report, traces = stability_report(result, t_start=start, name=s.name)
    return report, traces, result


def stability_figure(report: StabilityReport, traces: dict):
    """|ẽ(t)| and |σ(t)| (log scale) with the bounds γ (52) and eq. (53) over the window."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 5.4), layout="constrained")
    ax_e, ax_s = fig.subplots(2, 1, sharex=True)
    t, w = traces["t"], traces["window"]
    tiny = 1e-12
    panels = ((ax_e, np.abs(traces["e_tilde"]), report.gamma, "|ẽ| [rad/s²]", "γ (52)"),
              (ax_s, np.abs(traces["sigma"]), report.sigma_bound, "|σ| [rad/s]", "bound (53)"))
    for ax, y, bound, label, bname in panels:
        ax.semilogy(t, np.maximum(y, tiny), color="0.6", lw=0.7, label="simulated")
        ax.semilogy(t[w], np.maximum(y[w], tiny), color="black", lw=0.8, label="in window")
        if math.isfinite(bound):
            ax.axhline(bound, color="tab:red", ls="--", label=f"{bname} = {bound:.3g}")
        ax.axvspan(report.window_start, report.window_end, color="tab:blue", alpha=0.06)
        top = max(float(np.max(y)), bound if math.isfinite(bound) else 0.0, tiny)
        ax.set_ylim(bottom=1e-6 * top)
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize=8)
    ax_s.set_xlabel("t [s]")
    ks = "holds" if report.k_s_condition else "fails"
    ob = "holds" if report.observer_condition else "fails"
    ax_e.set_title(f"{report.scenario}: k_s − ½ = {report.k_s_margin:.3g} ({ks}), "
                   f"∂p/∂σ − 1 = {report.observer_margin:.3g} ({ob}), μ = {report.mu:.3g} rad/s³",
                   fontsize=9)
    return fig
