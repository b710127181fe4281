"""The command line's jobs as Python functions, for scripts and notebooks.

Each takes a scenario — a shipped name (``"paper-08"``), a TOML path or a
:class:`~flexarm.io.scenario.Scenario` — and ``overrides={key: value}``, the keys of
``flexarm run --set`` with Python values (``{"plant.link.tip_mass": 2.0,
"sim.duration": 5.0}``), and returns objects to keep working with::

    import flexarm

    r = flexarm.run("paper-08")
    r.metrics["e_p_deg"], r.verdict.passed
    table = flexarm.monte_carlo("paper-08", dist={"plant.link.tip_mass": "rel(5%)"},
                                samples=8, seed=1)
    table = flexarm.sweep("paper-08", grid={"controller.desired_force": [15.0, 20.0]})

The numbers are the command line's: ``flexarm run --json`` prints :attr:`run`'s
``metrics``, ``flexarm mc``/``sweep`` write the table these return (tests pin them equal).
Studies (``sweep``, ``monte_carlo``, ``study``) write nothing unless given a
``directory`` (then they resume like the command); ``progress=None`` shows a progress bar
on a terminal or in a notebook, ``False`` silences it.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .analysis.stability import scenario_stability, stability_figure
from .analysis.verdict import run_verdict
from .errors import ParameterError
from .evaluation.compare import DEFAULT_CONTROLLERS, compare as _compare
from .io.scenario import (
    Scenario,
    override_items,
    override_literal,
    run_scenario,
    run_summary,
    scenario_metrics,
    scenario_of,
    scenario_to_toml,
)
from .studies.montecarlo import mc_plan
from .studies.paper import run_paper_study
from .studies.runner import _in_notebook, run_plan
from .studies.sweep import sweep_plan
from .tuning.outputs import (
    best_scenario,
    convergence_figure,
    pareto_figure,
    summary,
    trials_table,
    write_outputs,
)
from .tuning.study import completed, make_problem, run_tune

__all__ = ["StabilityCheck", "Tuning", "compare", "monte_carlo", "run", "stability", "study",
           "sweep", "tune"]


def _progress(progress) -> bool:
    return True if progress is None else bool(progress)


# ------------------------------------------------------------------------------ one run
def run(scenario, overrides=None, *, raise_on_failure: bool = False):
    """Simulate a scenario; returns its :class:`~flexarm.sim.result.SimulationResult` with
    ``.metrics`` (the keys of ``flexarm run --json``), ``.verdict``
    (:class:`~flexarm.analysis.verdict.Verdict`) and ``.scenario`` filled in.

    A run that diverges or fails is returned with its status and message (its verdict says
    so); ``raise_on_failure=True`` raises :class:`~flexarm.errors.SimulationError` instead.
    """
    s = scenario_of(scenario, overrides)
    result = run_scenario(s, raise_on_failure=raise_on_failure)
    metrics = scenario_metrics(s, result)
    verdict = run_verdict(s, result, metrics)
    return dataclasses.replace(result, metrics=run_summary(s, result, metrics, verdict),
                               verdict=verdict, scenario=s)


# ------------------------------------------------------------------------------ studies
def _table(result):
    """A study's table with what made it in ``attrs`` (its kind, key, config, directory)."""
    table = result.table
    table.attrs = {"study": result.plan.kind, "name": result.plan.name,
                   "key": result.plan.key(), "config": result.plan.config,
                   "directory": None if result.directory is None else str(result.directory),
                   "summary": result.summary()}
    return table


def sweep(scenario, grid: Mapping[str, Sequence] | Sequence[str], *, mode: str = "grid",
          overrides=None, directory=None, workers: int | None = None, scheduler=None,
          chunk_size: int | None = None, progress=None):
    """A sweep (``flexarm sweep``): ``grid={key: [values]}`` (or ``["key=v1,v2", …]`` as
    ``--grid`` takes them, relative ``-20%,0%,+20%`` and ``lin(a,b,n)`` included), the full
    grid or ``mode="oat"`` (one at a time). Returns the table (a pandas DataFrame, one row
    per run, the columns of ``runs.parquet``)."""
    base = scenario_of(scenario, overrides)
    if isinstance(grid, Mapping):
        axes = [f"{k}={','.join(override_literal(k, v) for v in values)}"
                for k, values in grid.items()]
    else:
        axes = list(grid)
    plan = sweep_plan(base, axes, mode=mode, chunk_size=chunk_size)
    return _table(run_plan(plan, directory=directory, workers=workers, scheduler=scheduler,
                           progress=_progress(progress)))


def monte_carlo(scenario, dist: Mapping[str, str] | Sequence[str], *, samples: int,
                seed: int = 0, overrides=None, directory=None, workers: int | None = None,
                scheduler=None, chunk_size: int | None = None, progress=None):
    """A Monte Carlo study (``flexarm mc``): ``dist={key: "rel(5%)"}`` (``uniform(a, b)``,
    ``normal(mean, std)``, ``rel(p%)``, ``relnormal(p%)``), ``samples`` runs, each seeded
    from (``seed``, its index). Returns the table (a pandas DataFrame, one row per sample,
    the columns of ``runs.parquet``)."""
    base = scenario_of(scenario, overrides)
    dists = ([f"{k}={v}" for k, v in dist.items()] if isinstance(dist, Mapping)
             else list(dist))
    plan = mc_plan(base, dists, samples=samples, seed=seed, chunk_size=chunk_size)
    return _table(run_plan(plan, directory=directory, workers=workers, scheduler=scheduler,
                           progress=_progress(progress)))


def study(name: str, *, scenario=None, overrides=None, duration: float | None = None,
          directory=None, workers: int | None = None, scheduler=None, progress=None):
    """One of the paper's robustness studies (``flexarm study``: environment, payload,
    motor, payload-motor, observer) on ``scenario`` (default paper-08): returns its
    :class:`~flexarm.studies.paper.StudyReport` (``.claims`` beside our numbers,
    ``.table``, ``.figures``)."""
    sets = override_items(overrides)
    path = None
    if isinstance(scenario, Scenario):  # the study reads a file: write this one down
        import tempfile

        tmp = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False, encoding="utf-8")
        with tmp:
            tmp.write(scenario_to_toml(scenario))
        path = scenario = tmp.name
    try:
        return run_paper_study(name, workers=workers, scheduler=scheduler,
                               progress=_progress(progress), duration=duration,
                               directory=directory, sets=sets,
                               scenario=None if scenario is None else str(scenario))
    finally:
        if path is not None:
            Path(path).unlink(missing_ok=True)


def compare(scenario, controllers: Sequence[str] | None = None, *, overrides=None,
            robustness: bool = False, mc: int = 0, seed: int = 0,
            params: Mapping[str, Mapping] | None = None, progress=None):
    """Every controller of ``controllers`` (registered names or controller objects, e.g.
    a trained policy as a Python controller; default the built-in battery) on one scenario
    (``flexarm compare``); returns the
    :class:`~flexarm.evaluation.compare.Comparison` (``.table()``, per-controller runs)."""
    s = scenario_of(scenario, overrides)
    say = None if progress is False else (lambda line: print(line, file=sys.stderr))
    return _compare(s, tuple(controllers) if controllers else DEFAULT_CONTROLLERS,
                    robustness=robustness, mc=mc, seed=seed,
                    params=dict(params) if params else None, progress=say)


# ------------------------------------------------------------------------------ tuning
@dataclasses.dataclass(frozen=True)
class Tuning:
    """A finished tuning study (``flexarm tune``): ``summary`` is the command's ``--json``
    object (``best_value``, ``best_params``, ``n_trials``, ``baseline_value``, …),
    ``trials`` its ``trials.parquet`` (one row per completed trial), ``best`` the best
    feasible gains as a :class:`~flexarm.io.scenario.Scenario` (``best.toml``; None when
    no trial completed), ``written`` the files left in ``directory`` (none without one)."""

    summary: dict
    trials: Any
    best: Any
    directory: Path | None
    written: tuple[Path, ...]

    @property
    def best_params(self) -> dict:
        """The best trial's values by scenario key."""
        return dict(self.summary["best_params"])

    @property
    def best_value(self) -> float | None:
        return self.summary["best_value"]

    def figures(self) -> dict:
        """``convergence`` (value per trial, best so far) and ``pareto`` (nominal against
        robust value): matplotlib Figures."""
        return {"convergence": convergence_figure(self.trials),
                "pareto": pareto_figure(self.trials)}


def _param_texts(params) -> list[str]:
    """``params`` as ``--param`` texts: already texts, or a mapping key → (low, high),
    (low, high, "log" | "int") or a list of choices."""
    if not isinstance(params, Mapping):
        if isinstance(params, str):
            return [params]
        return [str(p) for p in params]
    out = []
    for key, space in params.items():
        if isinstance(space, tuple) and len(space) in (2, 3):
            out.append(f"{key}=" + ":".join(str(x) for x in space))
        elif isinstance(space, (list, tuple)):
            out.append(f"{key}=" + ",".join(override_literal(key, c) for c in space))
        else:
            raise ParameterError(f"tune: params[{key!r}] = {space!r}: expected (low, high), "
                                 "(low, high, 'log' | 'int') or a list of choices")
    return out


class _TuneBar:
    """The trials done and the best value so far: a rich bar on a terminal or in a
    notebook (stderr), nothing elsewhere."""

    def __init__(self, total: int, enabled: bool):
        self._p = None
        if not (enabled and (sys.stderr.isatty() or _in_notebook())):
            return
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

        self._p = Progress("tune", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                           "[dim]{task.description}", console=Console(stderr=True),
                           transient=True)
        self._task = self._p.add_task("", total=total)
        self._p.start()

    def __call__(self, study, done: int, total: int) -> None:
        if self._p is None:
            return
        try:
            best = f"best {study.best_value:.4g}"
        except ValueError:  # no trial complete yet
            best = ""
        self._p.update(self._task, completed=done, description=best)

    def close(self) -> None:
        if self._p is not None:
            self._p.stop()


def tune(scenario, params, *, overrides=None, objective: str | None = None,
         trials: int = 20, dist: Mapping[str, str] | Sequence[str] | None = None,
         robust_samples: int | None = None, corners=None, robust: str = "worst",
         no_worse: Sequence[str] = (), max_saturation: float | None = None,
         max_force_error: float | None = None, recipe: str | None = None, seed: int = 0,
         workers: int = 1, directory=None, progress=None, on_start=None) -> Tuning:
    """Tune a scenario's gains with CMA-ES (``flexarm tune``): returns a :class:`Tuning`.

    ``params`` are the searched keys, as ``--param`` texts (``["controller.k_s=0.01:10:log"]``)
    or a mapping (``{"controller.k_s": (0.01, 10, "log"), "controller.k0": (10, 400)}``);
    ``objective`` an expression of the run's metrics (default ``e_p_deg + e_f_N/20``);
    ``dist`` makes it robust over Monte Carlo samples of the plant (``{"plant.link.tip_mass":
    "rel(50%)"}``, ``robust_samples`` of them, aggregated by ``robust``), ``corners`` over the
    paper's study corners. With ``directory`` the study lives there (``tune.db``: a rerun
    resumes, like the command) and its outputs are written; without, it runs in a temporary
    directory that is removed. The first trial is always the scenario's own gains.
    ``on_start(problem)``, if given, is called once the problem is checked, before the
    first trial (the command line says there that it compiles).
    """
    import tempfile

    s = scenario_of(scenario, overrides)
    dists = ([f"{k}={v}" for k, v in dist.items()] if isinstance(dist, Mapping)
             else list(dist or ()))
    problem = make_problem(s, _param_texts(params), objective=objective, dists=dists,
                           robust_samples=robust_samples, corners=corners, robust=robust,
                           seed=seed, no_worse=no_worse, max_saturation=max_saturation,
                           max_force_error=max_force_error, recipe=recipe)
    if on_start is not None:
        on_start(problem)
    scratch = tempfile.TemporaryDirectory(prefix="flexarm-tune-") if directory is None else None
    where = Path(scratch.name if scratch is not None else directory)
    bar = _TuneBar(trials, _progress(progress))
    try:
        study = run_tune(problem, where, trials, on_trial=bar, workers=workers)
        done = completed(study)
        written = tuple(write_outputs(problem, done, where)) if scratch is None else ()
        return Tuning(summary=summary(problem, done), trials=trials_table(problem, done),
                      best=best_scenario(problem, done),
                      directory=None if scratch is not None else where, written=written)
    finally:
        bar.close()
        if scratch is not None:
            scratch.cleanup()


# ------------------------------------------------------------------------------ §4 check
@dataclasses.dataclass(frozen=True)
class StabilityCheck:
    """The paper's §4 conditions and bounds for a run (``flexarm stability``): ``report``
    (:class:`~flexarm.analysis.stability.StabilityReport`; ``report.to_dict()`` is the
    command's ``--json``), the ``traces`` behind it and the ``result`` of the run;
    :meth:`figure` draws |ẽ| and |σ| against their bounds."""

    report: Any
    traces: dict
    result: Any

    def figure(self):
        return stability_figure(self.report, self.traces)


def stability(scenario, overrides=None, *, t_start: float | None = None) -> StabilityCheck:
    """The §4 check of an APIDSMC scenario (eqs. 48–53 beside the simulated sups), over
    the window from ``t_start`` (default: the command's)."""
    report, traces, result = scenario_stability(scenario_of(scenario, overrides),
                                                t_start=t_start)
    return StabilityCheck(report=report, traces=traces, result=result)
