"""The report's section on tuned gains: the stored result of ``flexarm tune paper-08
--recipe paper-claims`` (:mod:`flexarm.tuning.recipes`) and the §6.3–6.5 studies run with
traces on its best gains beside Table II's.

The tuning itself is not run here (hundreds of trials): the section reads a stored
``tune.json`` (:data:`RESULT`, shipped in the package). To regenerate it::

    flexarm tune paper-08 --recipe paper-claims -n 1000 -o DIR
    cp DIR/tune.json src/flexarm/report/data/paper-claims-tune.json

The studies are run here, with traces, on both sets of gains (``flexarm study NAME --set
KEY=VALUE …`` gives the same numbers): the claims' own measure, max |θt − θt,nominal|
before the first contact, which the recipe could only bound (the batch kernel keeps no
traces).
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

from ..analysis.claims import Claim, StudyReport
from .section import QUICK_DURATION, make_section, section_failure

KEY = "tuning"
SECTION = "Not in the paper:"
TITLE = "Tuned gains: is there an APIDSMC + DO gain set that meets §6.3–6.5?"
#: the stored tuning result (a ``tune.json``), package data
RESULT = "paper-claims-tune.json"
#: the claims the recipe searches for: study, section, bound [deg], what is perturbed
CLAIM_STUDIES = (("payload", "§6.3", 0.7, "m ±25/50 %"),
                 ("motor", "§6.4", 0.8, "J, v ±20 %"),
                 ("payload-motor", "§6.5", 0.6, "m ±25 % × v ±10 %"))
#: Table III (with DO), as printed: e_p [deg], e_f [N], RMSE, RMSV [V]
TABLE_III = (("e_p_deg", "e_p [deg]", 0.3132), ("e_f_N", "e_f [N]", 0.2422),
             ("rmse", "RMSE", 0.554), ("rmsv_V", "RMSV [V]", 1.8618))
LOST_FORCE_PCT = 5.0


def load_result(path=None) -> dict:
    """The stored tuning summary (``tune.json``): shipped, or the file ``path``."""
    if path is not None:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    text = resources.files("flexarm.report").joinpath("data", RESULT).read_text(
        encoding="utf-8")
    return json.loads(text)


def gain_sets(result: dict) -> list[str]:
    """The best gains as ``--set`` overrides."""
    from ..io.scenario import format_value  # deferred: numba

    return [f"{k}={format_value(v)}" for k, v in result["best_params"].items()]


def study_numbers(report) -> dict:
    """What the claims measure, from a :class:`StudyReport` of a paper study."""
    t = report.table
    pert = t[t["run"] != t["nominal_run"]]
    done = pert["status"] == "completed"
    err = pert["force_error_abs_pct"].to_numpy(dtype=float)
    nominal = t[t["run"] == t["nominal_run"]].iloc[0]
    v = "plant.motor.viscous_friction:pct"
    plus = pert[pert[v] >= 0] if v in pert else pert.iloc[:0]
    return {"deviation_deg": float(pert["free_deviation_deg"].max()),
            # the v ≥ v_n runs, the only cases §6.4–6.5's text names (NaN: no v axis)
            "deviation_v_plus_deg": (float(plus["free_deviation_deg"].max()) if len(plus)
                                     else float("nan")),
            "n_runs": int(len(pert)), "n_not_completed": int((~done).sum()),
            "n_contact_lost": int((~(err <= LOST_FORCE_PCT)).sum()),
            "force_error_max_pct": float(err.max()),
            "nominal": {k: float(nominal[k]) for k, _, _ in TABLE_III}}


def claims_comparison(result: dict, *, duration: float | None = None, workers=None) -> dict:
    """{"table2": {study: numbers}, "tuned": {study: numbers}} (:func:`study_numbers`)."""
    from ..studies.paper import run_paper_study  # deferred: numba

    out = {}
    for which, sets in (("table2", []), ("tuned", gain_sets(result))):
        out[which] = {name: study_numbers(run_paper_study(name, duration=duration,
                                                          workers=workers, sets=sets))
                      for name, _, _, _ in CLAIM_STUDIES}
    return out


def _fmt_dev(n: dict) -> str:
    bad = n["n_not_completed"] + n["n_contact_lost"]
    text = f"{n['deviation_deg']:.3f}°"
    if bad:
        text += (f" ({n['n_not_completed']} of {n['n_runs']} runs did not complete, "
                 f"{n['n_contact_lost']} lost the contact)")
    return text


def comparison_table(result: dict, numbers: dict):
    """One row per gain, per claim and per Table III metric: paper, Table II, tuned."""
    import pandas as pd

    rows = []
    for k, v in result["best_params"].items():
        base = result["baseline_params"][k]
        rows.append({"quantity": k, "paper": f"{base:.6g}", "Table II gains": f"{base:.6g}",
                     "tuned gains": f"{v:.6g}"})
    for name, sec, bound, what in CLAIM_STUDIES:
        rows.append({"quantity": f"{sec} max free-motion deviation, {what}",
                     "paper": f"≤ {bound:g}°" + (", stable" if name == "motor" else ""),
                     "Table II gains": _fmt_dev(numbers["table2"][name]),
                     "tuned gains": _fmt_dev(numbers["tuned"][name])})
        if name == "motor":
            rows.append({"quantity": f"{sec} the same over v ≥ v_n only (the cases the text "
                         "names)", "paper": f"≤ {bound:g}°",
                         **{col: f"{numbers[w][name]['deviation_v_plus_deg']:.3f}°"
                            for col, w in (("Table II gains", "table2"),
                                           ("tuned gains", "tuned"))}})
    worst = {w: max(numbers[w][n]["force_error_max_pct"] for n, *_ in CLAIM_STUDIES)
             for w in ("table2", "tuned")}
    rows.append({"quantity": "§6.3–6.5 worst |F_e(t_f) − F_d|/F_d", "paper": "0 %",
                 "Table II gains": f"{worst['table2']:.3g} %",
                 "tuned gains": f"{worst['tuned']:.3g} %"})
    for k, label, paper in TABLE_III:
        rows.append({"quantity": f"nominal {label}", "paper": f"{paper:g}",
                     "Table II gains": f"{numbers['table2']['payload']['nominal'][k]:.4g}",
                     "tuned gains": f"{numbers['tuned']['payload']['nominal'][k]:.4g}"})
    return pd.DataFrame(rows)


def _claims(numbers: dict) -> list:
    claims = []
    for name, sec, bound, what in CLAIM_STUDIES:
        n = numbers["tuned"][name]
        stable = n["n_not_completed"] == 0 and n["n_contact_lost"] == 0
        dev = n["deviation_deg"]
        ok = stable and math.isfinite(dev) and dev <= bound
        why = ""
        if not stable:
            why = "a perturbed run did not complete or lost the contact"
        elif not ok:
            why = f"ours exceeds the bound ({dev:.3g}° > {bound:g}°)"
        claims.append(Claim(sec, f"with the tuned gains, {what}: the maximum free-motion "
                            f"deviation from the nominal case is less than {bound:g}° and "
                            "every run completes with the contact kept",
                            f"< {bound:g}°", _fmt_dev(n),
                            "reproduced" if ok else "not supported" if not stable
                            else "differs", tolerance="ours ≤ bound, every run completed, "
                            f"|F_e(t_f) − F_d| ≤ {LOST_FORCE_PCT:g} % of F_d", reason=why))
    t2, tu = numbers["table2"]["payload"]["nominal"], numbers["tuned"]["payload"]["nominal"]
    worse = [label for k, label, _ in TABLE_III if tu[k] > t2[k]]
    claims.append(Claim(
        "Table III", "with the tuned gains the nominal Table III metrics are at least as good "
        "as with Table II's", "e_p, e_f, RMSE, RMSV ≤ Table II's",
        "; ".join(f"{label} {tu[k]:.4g} (Table II {t2[k]:.4g})" for k, label, _ in TABLE_III),
        "reproduced" if not worse else "differs", tolerance="each ≤ its Table II value",
        reason="" if not worse else f"worse than with Table II's gains: {', '.join(worse)}"))
    return claims


def tuning_study(*, duration: float | None = None, workers=None, result: dict | None = None):
    """A :class:`~flexarm.analysis.claims.StudyReport` of the stored tuning result."""
    result = load_result() if result is None else result
    numbers = claims_comparison(result, duration=duration, workers=workers)
    rep = StudyReport(name=KEY, section=SECTION, title=TITLE, claims=_claims(numbers),
                      table=comparison_table(result, numbers))
    found = result.get("best_feasible")
    wall = result.get("trials_wall_s")  # first start to last completion, pauses included
    rep.notes.append(
        f"The recipe ran {result['n_trials']} trials of {result['n_runs_per_trial']} ten-second "
        f"runs each" + (f" ({wall / 60:.1f} min from the first trial's start to the last's "
                        "end, pauses between resumed runs included)" if wall else "") + ": "
        f"{result['n_feasible']} feasible. " + (
            "A gain set meeting every constraint was found." if found else
            "No trial met every constraint; the best trade-off (the smallest summed excess) "
            "is shown, its remaining violations: "
            + ("; ".join(result.get("best_violations") or []) or "none recorded") + "."))
    rv = result.get("best_robust_value")
    if rv is not None:
        rep.notes.append(
            f"The recipe's objective bounds the claims' deviation by the triangle inequality "
            f"(max |θd − θt| of the run plus that of the nominal run, each over its claim's "
            f"bound): for the best gains the worst corner's bound is {rv:.3g}× its claim. The "
            "traced deviations above are the claims' own measure; the gap between the two is "
            "what the kernel, which keeps no traces, cannot see.")
    rep.notes.append("Regenerate: flexarm tune paper-08 --recipe paper-claims -n 1000 -o DIR, "
                     "then copy DIR/tune.json to src/flexarm/report/data/" + RESULT + "; the "
                     "studies: flexarm study payload --set KEY=VALUE … (the best gains).")
    if duration is not None:
        rep.notes.append(f"studies shortened to t_f = {duration:g} s (the paper's is 10 s)")
    return rep


def tuning_section(quick: bool, tick):
    """The report's Section (build.py's hook): the study, or why it is missing."""

    tick("tuned gains against §6.3–6.5")
    try:
        study = tuning_study(duration=QUICK_DURATION if quick else None)
    except ImportError as exc:
        return make_section(KEY, SECTION, TITLE, unavailable=f"section not available: {exc}")
    except Exception as exc:
        return make_section(KEY, SECTION, TITLE, unavailable=section_failure(exc))
    return make_section(KEY, SECTION, TITLE, study)
