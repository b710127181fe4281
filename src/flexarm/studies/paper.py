"""The paper's robustness studies (§6.2–§6.6) as named studies, with their claims.

The *plant* is perturbed; the controller and its fictitious arm keep the nominal
values (a scenario's ``nominal``). Every study runs on the paper scenario ``paper-08``
(λ = 0.8, F_d = 20 N, θe = 25°, t_f = 10 s; §6.2 states λ = 0.8, the others do not).

=================  =====  ==================================================  ======
name               §      runs (relative to the nominal value)                figure
=================  =====  ==================================================  ======
``environment``    6.2    F_d ∈ {15, 20, 25} N × k_e, v_e ∈ {−10, 0, +10} %   fig10
``payload``        6.3    tip mass m ∈ {−50, −25, 0, +25, +50} %              fig11
``motor``          6.4    J, v ∈ {−20, 0, +20} %                              fig12
``payload-motor``  6.5    m ∈ {−25, 0, +25} % × v ∈ {−10, 0, +10} %           fig13
``observer``       6.6    with / without the disturbance observer             fig14
=================  =====  ==================================================  ======

Our figures beside the paper's claims (each a :class:`flexarm.analysis.claims.Claim`):

* **free-motion deviation** — max over t before the first contact (of either run) of
  |θt − θt,nominal| in degrees, the nominal run being the one with the same F_d and
  unperturbed plant;
* **force error** — |F_e(t_f) − F_d| / F_d in %, at the last sample (t_f = 10 s);
  "steady-state error zero" is judged as ≤ 0.5 % at t_f (the force reaches F_d only
  asymptotically, spec §7).

Verdicts: a value the paper gives as "is/almost X" is *reproduced* within ±30 % of X;
a bound ("less than X", "a maximum of X") is *reproduced* when ours is within it. A
robustness claim our runs contradict — ours more than twice the paper's value or bound,
a perturbed run diverging or losing the contact force (more than 5 % off F_d at t_f),
the worst case at another corner — is *not supported*; anything between is *differs*.
The paper names only the v ≥ v_n cases of §6.4–§6.5; those claims are also checked on
that subset, labelled so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..analysis.claims import Claim, StudyReport
from ..errors import ParameterError
from ..figures import runs as plots
from ..figures.studies import failed_runs
from ..params import DEG_PER_RAD
from .runner import StudyPlan, Variant, run_plan
from ..io.scenario import apply_overrides, format_value, load_scenario
from .sweep import base_value

__all__ = ["PAPER_STUDIES", "PaperStudy", "paper_plan", "run_paper_study"]

VALUE_TOL = 0.30        # "is X" / "almost X": reproduced within ±30 %
ZERO_FORCE_PCT = 0.5    # "steady-state error zero": |F_e(t_f) − F_d|/F_d ≤ 0.5 %
LOST_FORCE_PCT = 5.0    # beyond this the force is not regulated at all (contact lost)
BASE_SCENARIO = "paper-08"

_SYMBOL = {"plant.link.tip_mass": "m", "plant.motor.inertia": "J",
           "plant.motor.viscous_friction": "v", "plant.environment.stiffness": "k_e",
           "plant.environment.damping": "v_e", "controller.desired_force": "F_d",
           "controller.observer": "DO"}


@dataclass(frozen=True)
class PaperStudy:
    """One of the paper's studies: which keys it perturbs, by how much, its figure."""

    name: str
    section: str
    title: str
    perturb: tuple[tuple[str, tuple[float, ...]], ...]   # key, relative changes in %
    figure: str
    groups: tuple[tuple[str, tuple], ...] = ()         # unperturbed settings (e.g. F_d)


PAPER_STUDIES: dict[str, PaperStudy] = {
    s.name: s for s in (
        PaperStudy("environment", "§6.2", "environment stiffness and damping ±10 %",
                   (("plant.environment.stiffness", (-10.0, 0.0, 10.0)),
                    ("plant.environment.damping", (-10.0, 0.0, 10.0))), "fig10",
                   groups=(("controller.desired_force", (15.0, 20.0, 25.0)),)),
        PaperStudy("payload", "§6.3", "tip mass (payload) ±50 %",
                   (("plant.link.tip_mass", (-50.0, -25.0, 0.0, 25.0, 50.0)),), "fig11"),
        PaperStudy("motor", "§6.4", "motor inertia and viscous friction ±20 %",
                   (("plant.motor.inertia", (-20.0, 0.0, 20.0)),
                    ("plant.motor.viscous_friction", (-20.0, 0.0, 20.0))), "fig12"),
        PaperStudy("payload-motor", "§6.5", "tip mass ±25 % with viscous friction ±10 %",
                   (("plant.link.tip_mass", (-25.0, 0.0, 25.0)),
                    ("plant.motor.viscous_friction", (-10.0, 0.0, 10.0))), "fig13"),
        PaperStudy("observer", "§6.6", "APIDSMC with vs without the disturbance observer",
                   (), "fig14", groups=(("controller.observer", (True, False)),)),
    )
}


def _base(duration: float | None, sets=(), scenario=None):
    base = load_scenario(BASE_SCENARIO if scenario is None else scenario)
    if sets:  # as `flexarm run --set`: the design (plant and controller's model) changes
        base = apply_overrides(base, list(sets))
    if duration is not None:
        if isinstance(duration, bool) or not isinstance(duration, (int, float)) \
                or not math.isfinite(duration):
            raise ParameterError(f"duration = {duration!r}: expected a number of seconds "
                                 f"> t_p = {base.metrics.t_p:g} s")
        if not duration > base.metrics.t_p:
            raise ParameterError(f"duration = {duration!r}: valid range duration > t_p = "
                                 f"{base.metrics.t_p:g} s (the force window of eq. 54)")
        base = apply_overrides(base, [f"sim.duration={format_value(float(duration))}"])
    return base


def _label(study: PaperStudy, group: dict, rel: dict) -> str:
    parts = [f"{_SYMBOL.get(k, k)} = {v:g} N" if k == "controller.desired_force"
             else ("with DO" if v else "without DO") if k == "controller.observer"
             else f"{_SYMBOL.get(k, k)} = {v}" for k, v in group.items()]
    changed = [f"{_SYMBOL.get(k, k)} {p:+.0f} %" for k, p in rel.items() if p != 0.0]
    if study.perturb:
        parts.append(", ".join(changed) if changed else "nominal")
    return ", ".join(parts)


def paper_plan(name: str, *, duration: float | None = None, chunk_size: int = 16,
               sets=(), scenario=None) -> StudyPlan:
    """The :class:`~flexarm.studies.runner.StudyPlan` of a named paper study (with traces).

    ``scenario`` (a shipped name or a file; default ``paper-08``) and ``sets`` (``--set``
    overrides of it, e.g. tuned gains) change the design every run starts from; the
    perturbations are relative to its values.
    """
    import itertools

    if name not in PAPER_STUDIES:
        raise ParameterError(f"study = {name!r}: unknown study; valid studies are "
                             f"{', '.join(PAPER_STUDIES)}")
    study = PAPER_STUDIES[name]
    base = _base(duration, sets, scenario)
    bases = {k: base_value(base, k) for k, _ in study.perturb}
    variants = []
    group_keys = [k for k, _ in study.groups]
    pert_keys = [k for k, _ in study.perturb]
    for gvals in itertools.product(*(vals for _, vals in study.groups)):
        group = dict(zip(group_keys, gvals, strict=True))
        for pvals in itertools.product(*(vals for _, vals in study.perturb)):
            rel = dict(zip(pert_keys, pvals, strict=True))
            params = dict(group)
            for k, p in rel.items():
                params[k] = float(bases[k]) * (1.0 + p / 100.0)
            for k, p in rel.items():
                params[k + ":pct"] = p
            overrides = tuple(f"{k}={format_value(v)}" for k, v in params.items()
                              if not k.endswith(":pct"))
            variants.append(Variant(overrides=overrides, params=params,
                                    label=_label(study, group, rel)))
    config = {"study": name, "section": study.section,
              "perturb": [[k, list(v)] for k, v in study.perturb],
              "groups": [[k, list(v)] for k, v in study.groups]}
    return StudyPlan(kind="paper", name=name, base=base, variants=tuple(variants),
                     config=config, chunk_size=chunk_size, traces=True)


# --------------------------------------------------------------------------- measures
def _nominal_of(table, study: PaperStudy) -> dict[int, int]:
    """run → the run of its group with every perturbation at 0 %."""
    pct_cols = [k + ":pct" for k, _ in study.perturb]
    group_cols = [k for k, _ in study.groups]
    out = {}
    for _, row in table.iterrows():
        mask = np.ones(len(table), dtype=bool)
        for c in group_cols:
            mask &= (table[c] == row[c]).to_numpy()
        for c in pct_cols:
            mask &= (table[c] == 0.0).to_numpy()
        nominal = table["run"][mask].to_numpy()
        out[int(row["run"])] = int(nominal[0]) if nominal.size else int(row["run"])
    return out


#: the "early" deviation stops this long before the first contact [s]
EARLY_MARGIN = 0.25


def _free_deviation(traces, table, run: int, nominal: int, margin: float = 0.0) -> float:
    """max |θt − θt,nominal| [deg] before the first contact of either run (minus ``margin``)."""
    t = np.asarray(traces["time"])
    tc = table.set_index("run")["t_contact_s"]
    ends = [float(tc[r]) for r in (run, nominal) if math.isfinite(float(tc[r]))]
    end = (min(ends) if ends else np.inf) - margin
    a = np.asarray(traces["tip_angle"].sel(run=run))
    b = np.asarray(traces["tip_angle"].sel(run=nominal))
    mask = (t < end) & np.isfinite(a) & np.isfinite(b)
    if not mask.any():
        return float("nan")
    return float(np.max(np.abs(a[mask] - b[mask]))) * DEG_PER_RAD


def _add_measures(table, traces, study: PaperStudy):
    nominal = _nominal_of(table, study)
    table = table.copy()
    table["nominal_run"] = [nominal[int(r)] for r in table["run"]]
    table["free_deviation_deg"] = [
        _free_deviation(traces, table, int(r), nominal[int(r)]) if traces is not None
        else float("nan") for r in table["run"]]
    table["free_deviation_early_deg"] = [
        _free_deviation(traces, table, int(r), nominal[int(r)], EARLY_MARGIN)
        if traces is not None else float("nan") for r in table["run"]]
    table["force_error_abs_pct"] = table["force_error_final_pct"].abs()
    ff = table.set_index("run")["force_final_N"]
    fd = table.get("controller.desired_force")
    fd = fd.to_numpy(dtype=float) if fd is not None else np.full(len(table), 20.0)
    table["force_change_pct"] = [
        100.0 * abs(float(ff[int(r)]) - float(ff[nominal[int(r)]])) / d
        for r, d in zip(table["run"], fd, strict=True)]
    return table


# --------------------------------------------------------------------------- verdicts
def _value_verdict(ours: float, paper: float, *, worse_is_contradiction: bool = True):
    if not math.isfinite(ours):
        return "not supported", "our run did not give a finite number (diverged)"
    if abs(ours - paper) <= VALUE_TOL * paper:
        return "reproduced", ""
    if ours > paper and worse_is_contradiction and ours > 2.0 * paper:
        return "not supported", (f"ours is {ours / paper:.1f}× the paper's: the response is "
                                 "far more sensitive than claimed")
    side = "smaller" if ours < paper else "larger"
    return "differs", f"ours is {side} than the paper's ({ours / paper:.2f}×)"


def _bound_verdict(ours: float, bound: float):
    if not math.isfinite(ours):
        return "not supported", "our run did not give a finite number (diverged)"
    if ours <= bound:
        return "reproduced", ""
    if ours <= 2.0 * bound:
        return "differs", f"ours exceeds the stated bound ({ours:.3g} > {bound:g}), by < 2×"
    return "not supported", (f"ours exceeds the stated bound {ours / bound:.1f}-fold "
                             f"({ours:.3g} > {bound:g})")


def _fmt_run(table, run: int) -> str:
    return str(table.set_index("run").loc[run, "label"])


def _status_note(table) -> list[str]:
    bad = table[table["status"] != "completed"]
    return [f"run {int(r['run'])} ({r['label']}): {r['status']} at t = "
            f"{r['failure_time_s']:.3g} s" for _, r in bad.iterrows()]


def _deviation_claims(study: PaperStudy, table, paper_value: float, paper_bound: float,
                      worst_at: dict[str, str], worst_text: str, section_c: str,
                      qualifier: str = "almost ") -> list[Claim]:
    pert = table[table["run"] != table["nominal_run"]]
    dev = pert["free_deviation_deg"].to_numpy(dtype=float)
    diverged = pert[pert["status"] != "completed"]
    if dev.size and np.all(np.isnan(dev)):
        worst_dev, worst_run = float("nan"), int(pert["run"].iloc[0])
    else:
        k = int(np.nanargmax(dev)) if dev.size else 0
        worst_dev, worst_run = float(dev[k]), int(pert["run"].iloc[k])
    if len(diverged):
        worst_dev_total = float("inf")
    else:
        worst_dev_total = worst_dev
    ours = f"{worst_dev:.3f}° at {_fmt_run(table, worst_run)}"
    if len(diverged):
        ours += f"; {len(diverged)} perturbed run(s) did not complete"
    claims = []
    v, why = _value_verdict(worst_dev_total, paper_value)
    claims.append(Claim(study.section, f"in free motion the maximum deviation from the nominal "
                        f"case is {qualifier}{paper_value:g}°",
                        f"{paper_value:g}°", ours, v,
                        tolerance=f"±{VALUE_TOL:.0%} of the paper's value", reason=why))
    row = table.set_index("run").loc[worst_run]
    at_corner = all(
        (row[k + ":pct"] > 0) if side == "max" else (row[k + ":pct"] < 0)
        for k, side in worst_at.items())
    claims.append(Claim(study.section, f"the largest deviation occurs at {worst_text}",
                        worst_text, f"at {_fmt_run(table, worst_run)}",
                        "reproduced" if at_corner else "not supported",
                        tolerance="same corner of the parameter box",
                        reason="" if at_corner else "our worst case is at another corner"))
    v, why = _bound_verdict(worst_dev_total, paper_bound)
    claims.append(Claim(section_c, f"(conclusion) the maximum deviation from the nominal case "
                        f"is less than {paper_bound:g}°", f"< {paper_bound:g}°", ours, v,
                        tolerance="ours ≤ bound", reason=why))
    return claims


def _zero_force_claims(study, table) -> list:
    """The zero-force-error claim over all runs, and over the v ≥ v_n runs."""
    return [_zero_force_claim(study, table),
            _zero_force_claim(study, table, table[table["plant.motor.viscous_friction:pct"] >= 0],
                              " (restricted to v ≥ v_n)")]


def _zero_force_claim(study: PaperStudy, table, rows=None, qualifier: str = "") -> Claim:
    """'The steady-state force error is zero' over ``rows`` (default all runs)."""
    rows = table if rows is None else rows
    text = ("in constrained motion the steady-state error of the force regulation is zero"
            + qualifier)
    tol = f"|F_e(t_f) − F_d|/F_d ≤ {ZERO_FORCE_PCT} % at t_f"
    ok = (rows["status"] == "completed").to_numpy()
    if not ok.all():
        labels = ", ".join(map(str, rows["label"][~ok].head(3)))
        return Claim(study.section, text, "0 %", f"{int((~ok).sum())} run(s) did not complete "
                     f"({labels})", "not supported", tolerance=tol,
                     reason="a perturbed run diverged or failed")
    err = rows["force_error_abs_pct"].to_numpy(dtype=float)
    k = int(np.argmax(err))
    worst = float(err[k])
    ours = f"max {worst:.3f} % at t_f ({rows['label'].iloc[k]})"
    far = rows[rows["force_error_abs_pct"] > LOST_FORCE_PCT]
    if len(far):
        finals = ", ".join(f"{lab}: F_e(t_f) = {f:.2f} N" for lab, f in
                           zip(far["label"].head(3), far["force_final_N"].head(3), strict=True))
        return Claim(study.section, text, "0 %", ours + f"; {len(far)} run(s) more than "
                     f"{LOST_FORCE_PCT:g} % off", "not supported", tolerance=tol,
                     reason=f"the force is not regulated in those runs ({finals}): the "
                            "contact is lost or oscillates (spec §7: a true v below the "
                            "nominal destabilises the flexible mode)")
    if worst <= ZERO_FORCE_PCT:
        return Claim(study.section, text, "0 %", ours, "reproduced", tolerance=tol)
    return Claim(study.section, text, "0 %", ours, "differs", tolerance=tol,
                 reason="the force approaches F_d only slowly (a slow integral mode, spec §7): "
                        "zero error is asymptotic, not reached by t_f")


def _restricted_deviation_claim(study: PaperStudy, table, paper_value: float) -> Claim:
    """The deviation claim over the runs with v ≥ nominal only (the cases the text names)."""
    rows = table[(table["plant.motor.viscous_friction:pct"] >= 0)
                 & (table["run"] != table["nominal_run"])]
    k = int(np.nanargmax(rows["free_deviation_deg"].to_numpy(dtype=float)))
    dev = float(rows["free_deviation_deg"].iloc[k])
    if not (rows["status"] == "completed").all():
        dev = float("inf")
    v, why = _value_verdict(dev, paper_value)
    return Claim(study.section, f"the maximum free-motion deviation is about {paper_value:g}° "
                 "(restricted to v ≥ v_n, the only cases the paper names)", f"{paper_value:g}°",
                 f"{dev:.3f}° at {rows['label'].iloc[k]}", v,
                 tolerance=f"±{VALUE_TOL:.0%} of the paper's value", reason=why)


def _early_note(table) -> str:
    """Where the free-motion deviation comes from: the ramp, or the last instants before impact."""
    pert = table[table["run"] != table["nominal_run"]]
    early = pert["free_deviation_early_deg"].to_numpy(dtype=float)
    if not early.size or not np.isfinite(early).any():
        return ""
    k = int(np.nanargmax(early))
    return (f"up to {EARLY_MARGIN:g} s before the first contact the largest deviation is "
            f"{early[k]:.3f}° ({pert['label'].iloc[k]}), against the maximum "
            f"{np.nanmax(pert['free_deviation_deg'].to_numpy(dtype=float)):.3f}° up to the "
            "contact itself: the controller servoes Block III's fictitious tip, computed with "
            "the nominal model, not the real tip, so the perturbed arm's tip error is not under "
            "feedback and grows as the arm nears the surface")


def _claims(study: PaperStudy, table) -> tuple[list[Claim], list[str]]:
    notes = _status_note(table)
    if study.name in ("payload", "motor", "payload-motor"):
        note = _early_note(table)
        if note:
            notes.append(note)
    if study.name == "environment":
        pert = table[table["run"] != table["nominal_run"]]
        done = pert["status"] == "completed"
        err = pert["force_error_abs_pct"].to_numpy(dtype=float)
        chg = pert["force_change_pct"].to_numpy(dtype=float)
        if done.all() and err.size:
            k = int(np.argmax(err))
            worst = float(err[k])
            ours = (f"max {worst:.3f} % ({_fmt_run(pert, int(pert['run'].iloc[k]))}); "
                    f"the perturbation itself moves F_e(t_f) by at most {np.max(chg):.3f} % of "
                    "F_d")
        else:
            worst, ours = float("inf"), f"{int((~done).sum())} perturbed run(s) did not complete"
        v, why = _bound_verdict(worst, 1.14)
        per_fd = []
        for fd, grp in pert.groupby("controller.desired_force"):
            per_fd.append(f"F_d = {fd:g} N: max {grp['force_error_abs_pct'].max():.3f} %")
        claims = [Claim("§6.2", "for F_d = 15, 20 and 25 N, a 10 % variation of k_e and v_e "
                        "leads to a maximum force-regulation error of 1.14 %", "≤ 1.14 %",
                        ours, v, tolerance="|F_e(t_f) − F_d|/F_d ≤ 1.14 % for every run",
                        reason=why)]
        notes.append("force error by F_d: " + "; ".join(per_fd))
        return claims, notes
    if study.name == "payload":
        claims = _deviation_claims(study, table, 0.7, 0.7, {"plant.link.tip_mass": "min"},
                                   "m = m_min = m_n − 0.5 m_n", "§7")
        claims.append(_zero_force_claim(study, table))
        return claims, notes
    if study.name == "motor":
        claims = _deviation_claims(study, table, 0.8, 0.8,
                                   {"plant.motor.inertia": "max",
                                    "plant.motor.viscous_friction": "max"},
                                   "J = J_max, v = v_max (+20 % each)", "§7", qualifier="")
        plus = table[(table["plant.motor.viscous_friction:pct"] >= 0)
                     & (table["run"] != table["nominal_run"])]
        minus = table[table["plant.motor.viscous_friction:pct"] < 0]
        notes.append(f"over the v ≥ nominal runs only (the cases the paper's text names) the "
                     f"maximum deviation is {plus['free_deviation_deg'].max():.3f}°; the "
                     f"v −20 % runs give {minus['free_deviation_deg'].max():.3f}° (the a·ẏ "
                     "term compensates viscous friction with the nominal v, spec §7)")
        claims.append(_restricted_deviation_claim(study, table, 0.8))
        claims += _zero_force_claims(study, table)
        return claims, notes
    if study.name == "payload-motor":
        claims = _deviation_claims(study, table, 0.5, 0.6,
                                   {"plant.link.tip_mass": "min",
                                    "plant.motor.viscous_friction": "max"},
                                   "m = m_min (−25 %), v = v_max (+10 %)", "§7")
        notes.append("§6.5's text says 'almost 0.5°', the conclusion (§7) 'less than 0.6°'; "
                     "both are checked")
        claims.append(_restricted_deviation_claim(study, table, 0.5))
        claims += _zero_force_claims(study, table)
        return claims, notes
    if study.name == "observer":
        t = table.set_index("controller.observer")
        w, wo = t.loc[True], t.loc[False]
        claims = []
        for metric, text, unit in (("e_p_deg", "free-motion tracking error e_p", "°"),
                                   ("e_f_N", "force-regulation error e_f", " N"),
                                   ("rmsv_V", "control voltage RMSV", " V"),
                                   ("free_tracking_error_max_deg",
                                    "max |θd − θt| before contact", "°")):
            a, b = float(w[metric]), float(wo[metric])
            ok = a < b
            claims.append(Claim("§6.6", f"with the observer the {text} is smaller than without",
                                "with < without", f"with {a:.4f}{unit}, without {b:.4f}{unit} "
                                f"(ratio {b / a if a else float('inf'):.2f})",
                                "reproduced" if ok else "not supported",
                                tolerance="strict inequality",
                                reason="" if ok else "ours is not smaller with the observer"))
        sat = float(w["time_saturated_s"])
        claims.append(Claim("§6.1/§6.6", "with the observer the voltage never reaches the "
                            "±10 V saturation", "never saturates",
                            f"max |u| = {float(w['u_max_V']):.2f} V, {sat:.3f} s at ±u_sat",
                            "reproduced" if sat == 0.0 else "not supported",
                            tolerance="time at ±u_sat = 0"))
        return claims, notes
    raise ParameterError(f"study = {study.name!r}: no claims defined")


# --------------------------------------------------------------------------- figures
def _figures(study: PaperStudy, table, traces, base=None) -> dict:
    """The study's paper figure from its traces: failed runs dash-dotted, stamped with ``base``."""
    if traces is None:
        return {}
    fn = getattr(plots, study.figure)
    sel = table
    if study.name == "environment":
        sel = table[table["controller.desired_force"] == 20.0]
    sel = sel[sel["run"].isin(np.asarray(traces["run"]))]
    runs = [int(r) for r in sel["run"]]
    labels = [str(lab) for lab in sel["label"]]
    if study.name == "observer":
        nominal = int(sel[sel["controller.observer"]]["run"].iloc[0])
    else:
        nominal = int(sel["nominal_run"].iloc[0])
    fd = float(sel["controller.desired_force"].iloc[0]) \
        if "controller.desired_force" in sel else 20.0
    return {study.figure: fn(traces, runs, labels, nominal=nominal, desired_force=fd,
                             scenario=base, failed=failed_runs(sel))}


def run_paper_study(name: str, *, workers: int | None = None, scheduler=None,
                    progress: bool = False, duration: float | None = None,
                    directory=None, sets=(), scenario=None) -> StudyReport:
    """Run one of :data:`PAPER_STUDIES`; returns its claims, figure and table.

    ``duration`` shortens the runs (seconds, > t_p = 4.5 s) for quick checks; the
    claims are about the paper's t_f = 10 s. ``directory`` keeps the study's files
    (and makes it resumable); ``workers``/``scheduler``: see
    :func:`flexarm.studies.runner.run_plan`; ``sets``/``scenario``: see :func:`paper_plan`.
    """
    plan = paper_plan(name, duration=duration, sets=sets, scenario=scenario)
    study = PAPER_STUDIES[name]
    result = run_plan(plan, directory=directory, workers=workers, scheduler=scheduler,
                      progress=progress)
    table = _add_measures(result.table, result.traces, study)
    claims, notes = _claims(study, table)
    if sets or scenario is not None:
        notes.append(f"design: {scenario or BASE_SCENARIO}"
                     + (f" with {', '.join(sets)}" if sets else ""))
    if duration is not None:
        notes.append(f"runs shortened to t_f = {duration:g} s (the paper's is 10 s)")
    figs = _figures(study, table, result.traces, plan.base)
    return StudyReport(name=name, section=study.section, title=study.title, claims=claims,
                       figures=figs, table=table, notes=notes)
