"""The paper's controller beyond its design model: a distributed-mass beam, tip contact and
realistic sensing (issue 6).

The controller is the paper's APIDSMC + DO (:class:`flexarm.control.apidsmc.APIDSMC`,
Table II through the per-degree rule), designed on the lumped paper plant: its
``nominal`` is always ``plant_preset("paper", contact_ratio=0.8)`` (lumped), whatever the
simulated plant. The simulated plants are

* ``lumped`` — the design model itself (the reference row);
* ``beam`` — the distributed-mass Euler–Bernoulli link of :mod:`flexarm.plant.beam_plant`
  (ρA from Table I's density and diameter, EI = c l/3, 10 elements, 3 clamped modes +
  the static-correction vector, no structural damping), at λ = 0.8 and at the tip,
  λ = 1, where the lumped contact model is singular;

and the sensing is ideal (the paper) or :data:`REALISTIC_SENSING`: a 1000-line encoder
with ×4 decoding on the motor shaft (2π/(4000 n) rad at the gear output), the motor rate
by differencing it, a strain gauge with 0.1 N·m white noise and a 0.1 N·m offset, and a
one-sample computation delay. Each option is also run alone on the beam at λ = 0.8 to
say which one matters.

:func:`run_evaluation` returns a :class:`flexarm.analysis.claims.StudyReport`: claims with
verdicts, figures with the lumped and beam runs on the same axes, a table of
:func:`flexarm.analysis.metrics.paper_metrics` per case, and the plain reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..analysis.claims import Claim, StudyReport
from ..analysis.metrics import paper_metrics
from ..control.apidsmc import APIDSMC
from ..errors import ParameterError
from ..params import DEG_PER_RAD, PlantParams, SensorParams, SimSettings, plant_preset
from ..plant import beam_plant
from ..plant.model import plant_vector
from ..sim.engine import simulate

#: encoder: 1000 lines × 4 on the motor shaft, seen through the gear (n = 50) [rad]
ENCODER_RESOLUTION = 2.0 * math.pi / (4000.0 * 50.0)
#: strain-gauge noise (std) and offset on Γ_l [N·m] (Γ_l in contact ≈ λ l F_d ≈ 16 N·m)
TORQUE_NOISE_STD = 0.1
TORQUE_OFFSET = 0.1
REALISTIC_SENSING = SensorParams(encoder_resolution=ENCODER_RESOLUTION, velocity="difference",
                                 torque_noise_std=TORQUE_NOISE_STD, torque_offset=TORQUE_OFFSET,
                                 computation_delay=True, seed=2024)
#: each realistic option alone (name → SensorParams), run on the beam at λ = 0.8
SINGLE_OPTIONS = {
    "encoder": SensorParams(encoder_resolution=ENCODER_RESOLUTION),
    "velocity difference": SensorParams(encoder_resolution=ENCODER_RESOLUTION,
                                        velocity="difference"),
    "torque noise": SensorParams(torque_noise_std=TORQUE_NOISE_STD, seed=2024),
    "torque offset": SensorParams(torque_offset=TORQUE_OFFSET),
    "delay": SensorParams(computation_delay=True),
}
#: the force "settles at F_d" when |F_e(t_f) − F_d| ≤ this fraction of F_d
FORCE_TOL = 0.01
#: λ̂ "converges" when |λ̂(t_f) − λ| ≤ this
LAMBDA_TOL = 0.01
#: beam and lumped "agree" on e_p, RMSV when within this relative difference
AGREE_RTOL = 0.10
#: first free-mode frequency: lumped and beam "agree" within this
FREQ_RTOL = 0.05

METRIC_COLUMNS = ("e_p_deg", "e_f_N", "rmse", "rmsv_V", "u_max_V", "time_saturated_s",
                  "t_contact_s", "n_separations", "force_final_N", "force_error_final_pct",
                  "lambda_hat_final", "lambda_settle_s", "free_tracking_error_max_deg")


@dataclass(frozen=True)
class Case:
    name: str
    link_model: str
    contact_ratio: float
    sensing: str
    sensors: SensorParams | None
    modal_damping: float = 0.0
    contact_ratio_max: float | None = None  # controller's upper bound of λ̂ (None: 0.95)


def _cases() -> list[Case]:
    real = REALISTIC_SENSING
    cases = [
        Case("lumped λ=0.8", "lumped", 0.8, "ideal", None),
        Case("beam λ=0.8", "beam", 0.8, "ideal", None),
        Case("beam λ=1 (tip)", "beam", 1.0, "ideal", None),
        Case("lumped λ=0.95", "lumped", 0.95, "ideal", None),
        Case("beam λ=0.95", "beam", 0.95, "ideal", None),
        Case("beam λ=0.8, ζ=0.0458", "beam", 0.8, "ideal", None, modal_damping=0.0458),
        Case("beam λ=1, λ̂ ≤ 0.99", "beam", 1.0, "ideal", None, contact_ratio_max=0.99),
        Case("lumped λ=0.8, realistic sensing", "lumped", 0.8, "realistic", real),
        Case("beam λ=0.8, realistic sensing", "beam", 0.8, "realistic", real),
        Case("beam λ=1, realistic sensing", "beam", 1.0, "realistic", real),
    ]
    cases += [Case(f"beam λ=0.8, {k} only", "beam", 0.8, k, s) for k, s in SINGLE_OPTIONS.items()]
    return cases


def _plant(case: Case) -> PlantParams:
    plant = plant_preset("paper", contact_ratio=case.contact_ratio, link_model=case.link_model)
    if case.modal_damping:  # Table I's ξ on every beam mode (the paper uses it nowhere)
        plant = plant.model_copy(update={"beam": plant.beam.model_copy(
            update={"modal_damping": case.modal_damping})})
    return plant


def _first_frequencies() -> tuple[float, float, np.ndarray]:
    """ω1 of the lumped link √(c/(m l²)), and the beam's reduced clamped frequencies [rad/s]."""
    lump = plant_preset("paper", contact_ratio=0.8)
    w_lumped = math.sqrt(lump.link.stiffness / (lump.link.tip_mass * lump.link.length**2))
    p = plant_vector(plant_preset("paper", contact_ratio=0.8, link_model="beam"))
    w_beam = beam_plant.modal_frequencies(p)
    from ..plant.beam import closed_form_frequencies  # deferred: scipy

    exact = closed_form_frequencies(beam_plant.beam_properties(p), 1)[0]
    return w_lumped, float(exact), w_beam


def run_cases(duration: float = 10.0):
    """Run every case; returns ``{name: (case, result, metrics)}``."""
    settings = SimSettings(duration=duration)
    nominal = plant_preset("paper", contact_ratio=0.8)
    controller = APIDSMC(nominal=nominal)
    out = {}
    for case in _cases():
        ctrl = controller if case.contact_ratio_max is None else APIDSMC(
            nominal=nominal, contact_ratio_max=case.contact_ratio_max)
        res = simulate(_plant(case), ctrl, settings, sensors=case.sensors)
        out[case.name] = (case, res, paper_metrics(res))
    return out


def _table(runs):
    import pandas as pd

    rows = []
    for name, (case, res, m) in runs.items():
        d = m.to_dict()
        row = {"case": name, "link_model": case.link_model, "contact_ratio": case.contact_ratio,
               "sensing": case.sensing, "modal_damping": case.modal_damping,
               "lambda_hat_max": case.contact_ratio_max or 0.95}
        row.update({k: (np.nan if d[k] is None else d[k]) for k in METRIC_COLUMNS})
        row["n_events"] = len(res.events)
        row["status"] = m.status
        row["substeps"] = res.substeps
        rows.append(row)
    return pd.DataFrame(rows).set_index("case")


def _figure_runs(runs, names, title):
    """Tip angle, contact force, applied voltage and λ̂ of several runs on the same axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 7.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    styles = ("-", "--", ":", "-.")
    for i, name in enumerate(names):
        _, res, _ = runs[name]
        t = res.t
        ls = styles[i % len(styles)]
        axes[0, 0].plot(t, res["tip_angle"] * DEG_PER_RAD, ls, lw=1.0, label=name)
        axes[0, 1].plot(t, res["contact_force"], ls, lw=1.0, label=name)
        axes[1, 0].plot(t, res["applied_voltage"], ls, lw=0.8, label=name)
        axes[1, 1].plot(t, res["lambda_hat"], ls, lw=1.0, label=name)
    _, first, _ = runs[names[0]]
    axes[0, 0].plot(first.t, first["theta_d"] * DEG_PER_RAD, color="0.6", lw=0.8, label="θd")
    axes[0, 0].set_ylabel("tip angle θt [deg]")
    axes[0, 1].axhline(first.controller.desired_force, color="0.6", lw=0.8, label="F_d")
    axes[0, 1].set_ylabel("contact force F_e [N]")
    axes[1, 0].set_ylabel("applied voltage [V]")
    axes[1, 1].set_ylabel("estimated contact ratio λ̂")
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    for ax in axes.flat:
        ax.grid(True, lw=0.3)
    axes[0, 1].legend(fontsize=7, loc="lower right")
    fig.suptitle(title, fontsize=10)
    return fig


def _rel(a: float, b: float) -> float:
    return (a - b) / b


def _claims(runs, freqs) -> list[Claim]:
    m = {name: mm for name, (_, _, mm) in runs.items()}
    fd = next(iter(runs.values()))[1].controller.desired_force
    claims = []
    w_lumped, w_exact, w_beam = freqs
    rel_w = _rel(w_lumped, w_exact)
    claims.append(Claim(
        section="§2", text="The lumped-mass model (massless link, tip mass, c = 3EI/l) gives the "
        "reduced link dynamics",
        paper="model used for design and simulation; the link's own mass is not modelled",
        ours=(f"ω1 lumped {w_lumped:.3f} rad/s vs distributed beam {w_exact:.3f} rad/s "
              f"(closed form; the lumped value is {rel_w:+.1%} off); the beam's next modes at "
              f"{w_beam[1]:.0f} and {w_beam[2]:.0f} rad/s are absent from the lumped model"),
        verdict="reproduced" if abs(rel_w) <= FREQ_RTOL else "differs",
        tolerance=f"|Δω1|/ω1 ≤ {FREQ_RTOL:.0%}",
        reason="" if abs(rel_w) <= FREQ_RTOL else "the beam's own mass (μ = m/ρAl ≈ 4) matters"))

    # no saturation, on every plant and sensing
    sat = {n: mm.time_saturated_s for n, mm in m.items()}
    umax = {n: mm.u_max_V for n, mm in m.items()}
    worst = max(umax, key=umax.get)
    ok = all(v == 0.0 for v in sat.values())
    claims.append(Claim(
        section="§6.1, §7", text="The control voltage is smooth and never saturates ±10 V",
        paper="never exceeds ±10 V",
        ours=f"max |u| = {umax[worst]:.2f} V ({worst}); saturated time "
             f"{max(sat.values()):.3f} s over all {len(m)} cases",
        verdict="reproduced" if ok else "differs", tolerance="no sample at ±u_sat in any case",
        reason="" if ok else f"saturates in {[n for n, v in sat.items() if v > 0]}"))

    # force regulation
    for name, label in (("beam λ=0.8", "on the distributed beam at λ = 0.8"),
                        ("beam λ=1 (tip)", "on the distributed beam with tip contact (λ = 1)"),
                        ("beam λ=0.8, realistic sensing",
                         "on the beam at λ = 0.8 with realistic sensing")):
        mm = m[name]
        err = (mm.force_final_N - fd) / fd
        ok = abs(err) <= FORCE_TOL
        reason = ""
        if not ok and m[name].lambda_hat_final >= 0.95 - 1e-9:
            reason = (f"λ̂ is held at its upper bound 0.95 (the lumped contact model of Block III "
                      f"is singular at λ = 1), so k_p of eq. (23) and F̂e are computed for the "
                      f"wrong contact point; the force settles {err:+.1%} off F_d (with the "
                      f"bound raised to 0.99: "
                      f"{(m['beam λ=1, λ̂ ≤ 0.99'].force_final_N - fd) / fd:+.1%})")
        elif not ok:
            reason = f"F_e(t_f) is {err:+.1%} off F_d"
        claims.append(Claim(
            section="§6.1", text=f"The contact force is regulated to F_d with null steady-state "
            f"error — {label}",
            paper=f"F_e → F_d = {fd:g} N", ours=f"F_e(t_f) = {mm.force_final_N:.3f} N "
            f"({err:+.2%}); lumped design model {m['lumped λ=0.8'].force_final_N:.3f} N",
            verdict="reproduced" if ok else "differs",
            tolerance=f"|F_e(t_f) − F_d| ≤ {FORCE_TOL:.0%} F_d", reason=reason))

    # contact-length estimation
    for name, lam in (("beam λ=0.8", 0.8), ("beam λ=1 (tip)", 1.0),
                      ("beam λ=0.8, realistic sensing", 0.8)):
        mm = m[name]
        dl = mm.lambda_hat_final - lam
        ok = abs(dl) <= LAMBDA_TOL
        reason = ""
        if not ok and lam == 1.0:
            reason = "λ̂ is bounded to [0.2, 0.95] (spec §3); λ = 1 is outside the lumped model"
        elif not ok:
            reason = "biased by the Γ_l offset (eq. 24 balances Γ_l^f against a shifted Γ_l)"
        claims.append(Claim(
            section="§3.2, Fig. 8", text=f"The contact length is estimated: λ̂ → λ ({name})",
            paper="λ̂ converges to the true λ", ours=f"λ̂(t_f) = {mm.lambda_hat_final:.4f} "
            f"(λ = {lam:g}, error {dl:+.4f})",
            verdict="reproduced" if ok else "differs", tolerance=f"|λ̂ − λ| ≤ {LAMBDA_TOL}",
            reason=reason))

    # free-motion tracking on the beam
    ep_l, ep_b = m["lumped λ=0.8"].e_p_deg, m["beam λ=0.8"].e_p_deg
    ok = abs(_rel(ep_b, ep_l)) <= AGREE_RTOL
    claims.append(Claim(
        section="§6.1, Fig. 7(a)", text="In free motion the tip follows the desired trajectory "
        "(the flexibility is compensated as an input disturbance) — on the distributed beam",
        paper="tip follows θd", ours=f"e_p = {ep_b:.4f}° on the beam vs {ep_l:.4f}° on the "
        f"lumped design model; max free error {m['beam λ=0.8'].free_tracking_error_max_deg:.3f}°",
        verdict="reproduced" if ok else "differs",
        tolerance=f"beam e_p within {AGREE_RTOL:.0%} of the design model's"))
    return claims


def _notes(runs, freqs) -> list[str]:
    m = {name: mm for name, (_, _, mm) in runs.items()}
    w_lumped, w_exact, w_beam = freqs
    L, B, B1 = m["lumped λ=0.8"], m["beam λ=0.8"], m["beam λ=1 (tip)"]
    L95, B95, B99 = m["lumped λ=0.95"], m["beam λ=0.95"], m["beam λ=1, λ̂ ≤ 0.99"]
    Lr, Br, B1r = (m["lumped λ=0.8, realistic sensing"], m["beam λ=0.8, realistic sensing"],
                   m["beam λ=1, realistic sensing"])
    fd = next(iter(runs.values()))[1].controller.desired_force
    single = {k: m[f"beam λ=0.8, {k} only"] for k in SINGLE_OPTIONS}
    beam = plant_preset("paper", contact_ratio=0.8, link_model="beam")
    l, m_tip = beam.link.length, beam.link.tip_mass
    m_beam = beam.beam.mass_per_length * l
    worst_single = max(single, key=lambda k: abs(single[k].force_final_N - B.force_final_N))
    small_beam = (abs(B.force_final_N - L.force_final_N) <= FORCE_TOL * fd
                  and abs(_rel(B.e_p_deg, L.e_p_deg)) <= AGREE_RTOL
                  and abs(_rel(B.rmsv_V, L.rmsv_V)) <= AGREE_RTOL)
    small_sensing = abs(Br.force_final_N - B.force_final_N) <= 2 * FORCE_TOL * fd
    n_ev = {name: len(res.events) for name, (_, res, _) in runs.items()}
    ev_single = {k: n_ev[f"beam λ=0.8, {k} only"] for k in SINGLE_OPTIONS}
    noisiest = max(ev_single, key=ev_single.get)
    Z = m["beam λ=0.8, ζ=0.0458"]
    notes = [
        ("The controller is the paper's APIDSMC + DO designed on the lumped plant (its nominal "
         "model, fictitious arm and λ̂ bounds unchanged); only the simulated plant and the "
         "sensing change."),
        (f"The distributed beam has the lumped model's static stiffness (EI = c l/3) but its "
         f"own mass ρA l = {m_beam:.2f} kg beside the {m_tip:.2f} kg tip mass: its first "
         f"frequency is {w_exact:.2f} rad/s against the lumped {w_lumped:.2f} rad/s, and it has "
         f"modes at {w_beam[1]:.0f} and {w_beam[2]:.0f} rad/s that the design model lacks."),
        (("At λ = 0.8 the controller hardly notices" if small_beam else
          "At λ = 0.8 the beam changes the run")
         + f": e_p {B.e_p_deg:.4f}° vs {L.e_p_deg:.4f}°, e_f {B.e_f_N:.3f} vs {L.e_f_N:.3f} N, "
         f"RMSV {B.rmsv_V:.3f} vs {L.rmsv_V:.3f} V, final force {B.force_final_N:.2f} vs "
         f"{L.force_final_N:.2f} N, λ̂ → {B.lambda_hat_final:.3f}."
         + (" The unmodelled modes lie well above the loop's bandwidth and are not excited "
            "enough to matter; the paper's 'disturbance' view of the flexibility survives a "
            "truer link." if small_beam else "")),
        (f"Tip contact (λ = 1), which the paper's model cannot represent, is where it changes: "
         f"λ̂ runs to its bound {B1.lambda_hat_final:.2f}, so the impedance stiffness (23) and "
         f"the force estimate are computed for λ = 0.95; the force settles at "
         f"{B1.force_final_N:.2f} N ({(B1.force_final_N - fd) / fd:+.1%}) and e_f grows to "
         f"{B1.e_f_N:.2f} N (from {B.e_f_N:.2f}). At λ = 0.95, inside the bounds, the beam "
         f"({B95.force_final_N:.2f} N, λ̂ {B95.lambda_hat_final:.3f}) and the lumped model "
         f"({L95.force_final_N:.2f} N, λ̂ {L95.lambda_hat_final:.3f}) both regulate, and "
         f"letting λ̂ reach 0.99 at the tip brings the force to {B99.force_final_N:.2f} N "
         f"(e_f {B99.e_f_N:.2f} N): the shortfall at the tip is the estimator's range, not the "
         "beam. (The lumped model of Block III is very stiff there: −3.6·10⁴ s⁻¹ at 0.99.)"),
        (("Realistic sensing costs little" if small_sensing else "Realistic sensing matters")
         + f": on the beam at λ = 0.8 the final force is {Br.force_final_N:.2f} N "
         f"({(Br.force_final_N - fd) / fd:+.2%}), λ̂ {Br.lambda_hat_final:.4f}, RMSV "
         f"{Br.rmsv_V:.3f} V (lumped with the same sensing: {Lr.force_final_N:.2f} N, λ̂ "
         f"{Lr.lambda_hat_final:.4f}); with tip contact {B1r.force_final_N:.2f} N. "
         "One option at a time (change of F_e(t_f) and e_p against the ideal beam run, and the "
         "run's event count): "
         + "; ".join(f"{k}: {single[k].force_final_N - B.force_final_N:+.3f} N, "
                     f"{single[k].e_p_deg - B.e_p_deg:+.4f}°, {ev_single[k]} events"
                     for k in SINGLE_OPTIONS)
         + f". The largest force change is from '{worst_single}': a Γ_l offset δ biases λ̂ by "
         f"about −δ/(l F_d) = {-TORQUE_OFFSET / (l * fd):+.4f} (measured "
         f"{single['torque offset'].lambda_hat_final - 0.8:+.4f}), since eq. (24) balances "
         "the fictitious arm's torque against the measured one; the controller cannot see "
         "the bias. "
         + ("The differenced rate changes nothing beyond the encoder because this controller "
            "never reads the measured rate (Block III differences θm itself). "
            if single["velocity difference"] == single["encoder"] else "")
         + "What the realistic sensors add is stick–slip chatter of the motor: "
         f"{n_ev['beam λ=0.8, realistic sensing']} events in the run vs {n_ev['beam λ=0.8']} "
         f"with ideal sensing, most from '{noisiest}'."),
        (f"Structural damping (Table I's ξ = 0.0458 on every beam mode; the paper uses it in no "
         f"equation): e_p {Z.e_p_deg:.4f}° vs {B.e_p_deg:.4f}° undamped, e_f {Z.e_f_N:.3f} vs "
         f"{B.e_f_N:.3f} N, final force {Z.force_final_N:.2f} vs {B.force_final_N:.2f} N."),
        ("The beam's measured Γ_l is the root bending moment −EI w''(0) of the modal model "
         "(what a strain gauge at the root reads), not the hub reaction the motor feels; with "
         "the static-correction vector both are equal in statics and differ only in fast "
         "transients."),
    ]
    return notes


def run_evaluation(*, duration: float = 10.0) -> StudyReport:
    """The APIDSMC + DO on the distributed beam (λ = 0.8, λ = 1) and with realistic sensing.

    Parameters
    ----------
    duration : float
        Simulated time of every run [s]; must exceed t_p = 4.5 s (the start of the force
        window of e_f) and be a whole number of 1 ms samples. 10 s is the paper's t_f.

    Returns
    -------
    StudyReport
        ``claims`` with verdicts, ``figures`` (name → matplotlib Figure; lumped and beam on
        the same axes), ``table`` (pandas DataFrame, one row per case: metrics of
        :func:`~flexarm.analysis.metrics.paper_metrics`, status, sub-steps) and ``notes``.
    """
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (
            math.isfinite(duration) and 4.5 < duration <= 1e4):
        raise ParameterError(f"run_evaluation: duration = {duration!r} must be a number in "
                             "(4.5, 1e4] s (the force window of e_f starts at t_p = 4.5 s)")
    runs = run_cases(float(duration))
    freqs = _first_frequencies()
    rep = StudyReport(name="beyond-design", section="beyond",
                      title="Beyond the design model: distributed-mass beam, tip contact and "
                            "realistic sensing")
    rep.table = _table(runs)
    rep.claims = _claims(runs, freqs)
    rep.notes = _notes(runs, freqs)
    rep.figures = {
        "beam_vs_lumped": _figure_runs(runs, ["lumped λ=0.8", "beam λ=0.8", "beam λ=1 (tip)"],
                                       "APIDSMC + DO (designed on the lumped model): lumped "
                                       "vs distributed beam"),
        "realistic_sensing": _figure_runs(
            runs, ["lumped λ=0.8", "beam λ=0.8", "lumped λ=0.8, realistic sensing",
                   "beam λ=0.8, realistic sensing"],
            "Ideal vs realistic sensing (encoder, differenced rate, Γ_l noise + offset, delay)"),
    }
    return rep
