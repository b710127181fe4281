"""Assemble the reproduction report: run the scenarios and studies, collect claims and figures.

:func:`build_report` returns a :class:`Report` that the writers (:mod:`.html`,
:mod:`.markdown`) lay out; figures are rendered to PNG once, here.

Sections, in the paper's order: Table III, §6.1 (nominal runs, Figs. 7–9), §6.2–6.5 (the
robustness studies of :mod:`flexarm.studies.paper`), §6.6 (observer comparison: the
nominal runs here, plus the study ``observer`` when available), then the evaluation
beyond the design model (:mod:`flexarm.evaluation.beyond_design`). A section whose module
does not import says so ("section not available: <reason>"); a section that fails while
running says so too, and the rest of the report is still written.
"""

from __future__ import annotations

import hashlib
import shlex
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime

from ..analysis.claims import VERDICTS
from ..io.results import versions
from .comparison import comparison_section
from .section import (  # noqa: F401  (Section re-exported)
    PAPER_FIGURES,
    QUICK_DURATION,
    Section,
    make_section,
    render_png,
    section_failure,
)
from .stability import stability_section
from .tuning import tuning_section

#: the paper's robustness studies, in the report's order: (study name, section)
STUDY_SECTIONS = (("environment", "§6.2"), ("payload", "§6.3"), ("motor", "§6.4"),
                  ("payload-motor", "§6.5"), ("observer", "§6.6"))

@dataclass
class Report:
    """Everything the report shows; written by :func:`write_html` and :func:`write_markdown`."""

    title: str
    sections: list[Section]
    readings: list[tuple[str, str, str]]
    provenance: dict[str, str]
    scenarios: dict[str, str]
    quick: bool = False

    def claims(self):
        return [c for s in self.sections for c in s.claims]

    def verdict_counts(self) -> dict[str, int]:
        counts = dict.fromkeys(VERDICTS, 0)
        for c in self.claims():
            counts[c.verdict] += 1
        return counts

    @property
    def unavailable(self) -> list[str]:
        return [f"{s.section} {s.title}: {s.unavailable}" for s in self.sections if s.unavailable]


# --------------------------------------------------------------------------- readings
def modelling_readings(scenario) -> list[tuple[str, str, str]]:
    """(topic, reading used, spec section) of the checked model, with this run's numbers."""
    p, c = scenario.plant, scenario.controller
    g = 180.0 / 3.141592653589793
    return [
        ("units", ("The paper computed with every angle in degrees; its Table I/II numbers are "
         "converted once to the SI arm they describe (m, J, v, c, k_e, v_e × g; η × g²; k_st, "
         f"φ ÷ g; g = 180/π): tip mass {p.link.tip_mass:.4g} kg, c = {p.link.stiffness:.4g} "
         "N·m/rad. Inside everything is SI; degrees appear only at the edges."), "§1"),
        ("Coulomb friction", (f"Karnopp stick–slip law, Γ_c = {p.friction.coulomb_torque:g} N·m "
         "(load side), not given by the paper."), "§2"),
        ("surface", (f"θe = {p.environment.surface_angle * g:g} deg (= θd(3 s)), not given by "
         f"the paper; contact is {p.environment.contact_law} (separates when F_e < 0)."), "§2"),
        ("contact model", ("Lumped link with the tip mass, contact at λl (eqs. 9–13); the point "
         "λl follows the static cantilever shape θc = θm + λ(3 − λ)/2 (θt − θm); 0 < λ < 1."),
         "§2"),
        ("Block III", (f"Fictitious arm driven by the measured θm; eq. (24) with α = "
         f"{c.learning_rate * scenario.sim.sample_time:g} per {scenario.sim.sample_time * 1e3:g}"
         f" ms sample, λ̂(0) = {c.initial_contact_ratio:g}, bounds [{c.contact_ratio_min:g}, "
         f"{c.contact_ratio_max:g}] (not given by the paper)."), "§3"),
        ("Block II", ("Target impedance eq. (20) as a filter driven by the estimated pressing "
         "force F̂e; k_p from eq. (23), k_d = k_p/3, k_m = k_p/100."), "§4"),
        ("Block IV", ("σ at velocity level (σ = ẏ − θ̇er); y is the fictitious arm's θt while "
         "free and θc in contact; the printed −|θ̇er| read as the signed feed-forward −θ̈er; "
         f"boundary layer φ = {c.boundary_layer * g:g} deg/s; no leakage on the gains."), "§5"),
        ("sampling", (f"T = {scenario.sim.sample_time * 1e3:g} ms, zero-order hold: the update "
         "at t_k sees the plant at t_k, its output is held on [t_k, t_{k+1})."), "§5"),
        ("metrics", ("e_p, e_f, RMSV of eqs. (54)–(55) with T = 1 ms, t_c = 3 s, t_p = 4.5 s, "
         "t_f = 10 s, windows inclusive, sums normalised by t_f, true tip angle and force, "
         "applied voltage; Table III's header read as (e_p, e_f, RMSE, RMSV)."), "§6"),
    ]


# --------------------------------------------------------------------------- build
def _nominal_sections(quick: bool, tick) -> list[Section]:
    from ..io.scenario import load_scenario, run_scenario, scenario_metrics  # deferred: numba
    from ..figures.runs import fig7, fig8, fig9, fig14, fig15  # deferred: pydantic
    from .nominal import (  # deferred: numba
        NOMINAL_SCENARIOS,
        measures,
        nominal_run_report,
        observer_nominal_report,
        table3_report,
    )
    from ..figures.table3 import table3_figure  # deferred: numba

    runs, meas = {}, {}
    for lam, names in NOMINAL_SCENARIOS.items():
        for key, name in zip(("with_do", "without_do"), names, strict=True):
            tick(f"running {name}")
            s = load_scenario(name)
            r = run_scenario(s)
            m = scenario_metrics(s, r)
            runs[(lam, key)] = (s, r, m)
            meas[(lam, key)] = measures(s, r, m)
    tick("Table III, §6.1, §6.6 claims and figures")
    t3 = table3_report(runs)
    t3.figures["table3"] = table3_figure(runs)
    nom = nominal_run_report(runs, meas)
    r08, r07 = runs[(0.8, "with_do")][1], runs[(0.7, "with_do")][1]
    labels = ("λ = 0.8", "λ = 0.7")
    colors = ("black", "tab:green")
    nom.figures["fig7"] = fig7(r08, r07, labels=labels, colors=colors)
    f8 = fig8(r08, r07, labels=labels, colors=colors)
    f8.axes[0].axhline(0.7, color="tab:blue", ls="-.", lw=1.0, label="true λ = 0.7")
    f8.axes[0].legend(loc="best", fontsize=8)
    nom.figures["fig8"] = f8
    nom.figures["fig9"] = fig9(r08, r07, labels=labels, colors=colors)
    obs = observer_nominal_report(runs, meas)
    for lam in NOMINAL_SCENARIOS:
        tag = f"{int(round(lam * 10)):02d}"
        obs.figures[f"fig14-lambda{tag}"] = fig14(runs[(lam, "with_do")][1],
                                                  runs[(lam, "without_do")][1])
        obs.figures[f"fig15-lambda{tag}"] = fig15(runs[(lam, "with_do")][1],
                                                  runs[(lam, "without_do")][1])
    return [
        make_section("table3", "Table III", t3.title, t3),
        make_section("nominal", "§6.1", nom.title, nom),
        make_section("observer-nominal", "§6.6", obs.title, obs),
    ]


def _study_sections(quick: bool, workers, tick) -> list[Section]:
    try:
        from ..studies.paper import run_paper_study  # deferred: numba
    except ImportError as exc:
        reason = f"section not available: {exc}"
        return [make_section(name, sec, f"Robustness study '{name}'", unavailable=reason)
                for name, sec in STUDY_SECTIONS]
    out = []
    for name, sec in STUDY_SECTIONS:
        tick(f"study {name} ({sec})")
        kwargs = {"workers": workers, "progress": False}
        if quick:
            kwargs["duration"] = QUICK_DURATION
        try:
            study = run_paper_study(name, **kwargs)
        except ImportError as exc:
            out.append(make_section(name, sec, f"Robustness study '{name}'",
                                unavailable=f"section not available: {exc}"))
            continue
        except Exception as exc:  # one failing study must not lose the rest of the report
            if _debug():
                traceback.print_exc(file=sys.stderr)
            out.append(make_section(name, sec, f"Robustness study '{name}'",
                                    unavailable=section_failure(exc)))
            continue
        out.append(make_section(name, study.section or sec, study.title or name, study))
    return out


def _evaluation_section(quick: bool, tick) -> Section:
    title = "Beyond the design model: distributed-mass beam and realistic sensing"
    try:
        from ..evaluation.beyond_design import run_evaluation  # deferred: numba
    except ImportError as exc:
        return make_section("beyond-design", "Not in the paper:", title,
                        unavailable=f"section not available: {exc}")
    tick("evaluation beyond the design model")
    try:
        study = run_evaluation(duration=QUICK_DURATION if quick else 10.0)
    except Exception as exc:
        return make_section("beyond-design", "Not in the paper:", title,
                            unavailable=section_failure(exc))
    # its own section label ("beyond") is not a section of the paper: one label for the report
    return make_section("beyond-design", "Not in the paper:", study.title or title, study)


def _debug() -> bool:
    import os

    return bool(os.environ.get("FLEXARM_DEBUG"))


def build_report(*, quick: bool = False, workers: int | None = None,
                 on_step: Callable[[str, int, int], None] | None = None) -> Report:
    """Run everything and return the :class:`Report`.

    ``quick`` shortens the studies (``duration`` = 6 s) and the evaluation; the four nominal
    runs keep the paper's 10 s (they take well under a second each). ``on_step(label, done,
    total)`` is called before each piece of work (the CLI's progress bar).
    """
    from ..io.scenario import load_scenario, scenario_to_toml  # deferred: numba


    total = 4 + 1 + len(STUDY_SECTIONS) + 1 + 1 + 1 + 1
    done = [0]

    def tick(label: str):
        if on_step is not None:
            on_step(label, done[0], total)
        done[0] += 1

    nominal = _nominal_sections(quick, tick)
    studies = _study_sections(quick, workers, tick)
    evaluation = _evaluation_section(quick, tick)
    comparison = comparison_section(quick, tick)
    stability = stability_section(quick, tick)
    tuning = tuning_section(quick, tick)
    by_key = {s.key: s for s in studies}
    sections = [nominal[0], nominal[1], *(by_key[n] for n, _ in STUDY_SECTIONS[:4]), nominal[2],
                by_key["observer"], evaluation, comparison, stability, tuning]
    if on_step is not None:
        on_step("writing", total, total)

    scenarios = {}
    from .nominal import NOMINAL_SCENARIOS  # deferred: numba

    for names in NOMINAL_SCENARIOS.values():
        for name in names:
            scenarios[name] = scenario_to_toml(load_scenario(name))
    v = versions()
    prov = {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": shlex.join(["flexarm", *sys.argv[1:]]) if sys.argv else "",
        "mode": "quick (shortened studies: numbers not comparable with the paper's)" if quick
        else "full",
        **{f"version {k}" if k not in ("python", "platform", "implementation", "machine")
           else k: val for k, val in v.items()},
        **{f"sha256 {name}": hashlib.sha256(text.encode()).hexdigest()[:16]
           for name, text in scenarios.items()},
    }
    return Report(
        title="flexarm reproduction report: adaptive sliding-mode impedance control of a "
              "single-link flexible manipulator",
        sections=sections, readings=modelling_readings(load_scenario("paper-08")),
        provenance=prov, scenarios=scenarios, quick=quick)
