"""The report's section comparing controllers (:mod:`flexarm.evaluation.compare`) on paper-08.

Not a section of the paper: its baselines are the classic ones of force control. It checks
the paper's Table III contrast (the observer lowers e_p, e_f and RMSV) and states, as notes,
how the baselines and the fixed-gain APIDSMC fare on the same arm.
"""

from __future__ import annotations

from ..analysis.claims import Claim, StudyReport
from .section import QUICK_DURATION, make_section, section_failure

KEY = "controllers"
TITLE = "Controllers compared: APIDSMC + DO against its ablations and classic baselines"


def comparison_study(*, duration: float = 10.0, robustness: bool = True):
    """A :class:`~flexarm.analysis.claims.StudyReport` of the five default controllers."""
    from ..evaluation.compare import compare  # deferred: numba
    from ..figures.compare import responses  # deferred: pydantic
    from ..io.scenario import apply_overrides, load_scenario  # deferred: numba

    s = load_scenario("paper-08")
    if duration != s.sim.duration:
        s = apply_overrides(s, [f"sim.duration={float(duration)!r}"])
    c = compare(s, robustness=robustness)
    table = c.table()
    rep = StudyReport(name=KEY, section="Not in the paper:", title=TITLE, table=table,
                      figures={"responses": responses(c)})
    do, nodo = c.runs["apidsmc"].summary, c.runs["apidsmc-no-do"].summary
    keys = (("e_p_deg", "e_p", "°"), ("e_f_N", "e_f", " N"), ("rmsv_V", "RMSV", " V"))
    lower = [k for k, _, _ in keys if do[k] < nodo[k]]
    rep.claims.append(Claim(
        "Table III", "the disturbance observer lowers e_p, e_f and RMSV",
        "with DO 0.3132°, 0.2422 N, 1.8618 V; without 0.6520°, 0.8060 N, 7.9284 V",
        "; ".join(f"{lab} {do[k]:.4g}{u} vs {nodo[k]:.4g}{u}" for k, lab, u in keys),
        "reproduced" if len(lower) == 3 else "differs",
        tolerance="each of the three lower with the observer",
        reason="" if len(lower) == 3 else
        f"lower with the observer only for {lower or 'none'} in our runs"))
    for name, cr in c.runs.items():
        m = cr.summary
        rob = cr.robustness or {}
        extra = (f"; §6.2–6.5 battery: worst free-motion deviation "
                 f"{rob.get('worst_deviation_deg') or float('nan'):.3g}°, "
                 f"{100 * rob.get('fraction_diverged', 0.0):.0f} % diverged") if rob else ""
        rep.notes.append(f"{name}: e_p {m['e_p_deg']:.4f}°, e_f {m['e_f_N']:.4f} N, RMSV "
                         f"{m['rmsv_V']:.3f} V, max |u| {m['u_max_V']:.2f} V, F_e(t_f) "
                         f"{m['force_final_N']:.2f} N (F_d {m['desired_force_N']:g} N){extra}")
    rep.notes.append("rigid-impedance and explicit-force read the true contact force (a sensor "
                     "at the contact point); the APIDSMC variants use Block III's estimate.")
    return rep


def comparison_section(quick: bool, tick):
    """The report's Section (build.py's hook): the study, or why it is missing."""

    try:
        # deferred: numba
        import flexarm.evaluation.compare  # noqa: F401
    except ImportError as exc:
        return make_section(KEY, "Not in the paper:", TITLE,
                        unavailable=f"section not available: {exc}")
    tick("controllers compared")
    try:
        study = comparison_study(duration=QUICK_DURATION if quick else 10.0,
                                 robustness=not quick)
    except Exception as exc:
        return make_section(KEY, "Not in the paper:", TITLE, unavailable=section_failure(exc))
    return make_section(KEY, "Not in the paper:", TITLE, study)
