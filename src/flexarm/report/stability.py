"""The report's §4 section: the paper's Lyapunov conditions and bounds (eqs. 48–53) beside
the simulated sups for paper-08 and paper-07, and what drives the v < v_nominal limit
cycle (:mod:`flexarm.analysis.stability`, ``docs/stability.md``)."""

from __future__ import annotations

from ..analysis.claims import Claim, StudyReport
from .section import QUICK_DURATION, make_section, section_failure

KEY = "stability"
SECTION = "§4"
TITLE = "Stability: the Lyapunov conditions and bounds (eqs. 48–53) against the runs"


def stability_study(*, duration: float = 10.0):
    """A :class:`~flexarm.analysis.claims.StudyReport` for paper-08 and paper-07."""
    import pandas as pd

    from ..analysis.stability import scenario_stability, stability_figure  # deferred: numpy
    from ..io.scenario import apply_overrides, load_scenario  # deferred: numba

    rows, figures = [], {}
    rep = StudyReport(name=KEY, section=SECTION, title=TITLE)
    for name in ("paper-08", "paper-07"):
        s = load_scenario(name)
        if duration != s.sim.duration:
            s = apply_overrides(s, [f"sim.duration={float(duration)!r}"])
        report, traces, _ = scenario_stability(s)
        rows.append({"scenario": name, **report.to_dict()})
        figures[f"bounds-{name}"] = stability_figure(report, traces)
        rep.claims.append(Claim(
            "§4, eq. (53)", "the sliding variable stays within the bound of eq. (53)",
            "|σ| ≤ (γ + √(γ² + 4 k_s μ γ))/(2 k_s) when k_s > ½ and ∂p/∂σ > 1",
            f"{name}: sup |σ| = {report.sup_sigma:.3g} rad/s, bound {report.sigma_bound:.3g} "
            f"rad/s; k_s − ½ = {report.k_s_margin:+.3g} "
            f"({'holds' if report.k_s_condition else 'fails'}), ∂p/∂σ − 1 = "
            f"{report.observer_margin:+.3g}",
            "reproduced" if report.sigma_bound_holds else "differs",
            tolerance="sup |σ| over the window after the transient ≤ the bound",
            reason="" if report.k_s_condition else
            "the bound holds although its condition k_s > ½ fails (Table II's k_s = 0.1): "
            "the condition is sufficient, not necessary"))
        rep.claims.append(Claim(
            "§4, eq. (52)", "the observer error stays within γ = μ/√(2(∂p/∂σ − 1))",
            "|ẽ| ≤ γ", f"{name}: sup |ẽ| = {report.sup_e_tilde:.3g}, γ = {report.gamma:.3g} "
            f"(μ = {report.mu:.3g}, from the run)",
            "reproduced" if report.e_tilde_bound_holds else "differs",
            tolerance="sup |ẽ| over the same window ≤ γ"))
    rep.table = pd.DataFrame(rows)
    rep.figures = figures
    rep.notes.append(
        "A true motor damping v below the nominal ends in a saturated limit cycle that the "
        "paper does not mention. The controller linearised at the contact equilibrium stays "
        "stable there, so the linear picture does not explain it; the gain adaptation of eq. "
        "(39) does: during free motion K_P and K_D run away (6 → 377 by 2.9 s at v −15 %), and "
        "η = 0 removes the limit cycle (docs/stability.md, flexarm.analysis.stability_map).")
    return rep


def stability_section(quick: bool, tick):
    """The report's Section (build.py's hook): the study, or why it is missing."""

    tick("stability bounds")
    try:
        study = stability_study(duration=QUICK_DURATION if quick else 10.0)
    except Exception as exc:
        return make_section(KEY, SECTION, TITLE, unavailable=section_failure(exc))
    return make_section(KEY, SECTION, TITLE, study)
