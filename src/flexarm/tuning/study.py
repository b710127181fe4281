"""Run a tuning study: Optuna's CMA-ES over scenario keys, one batch of runs per trial.

A trial sets the searched keys on the design (:func:`flexarm.io.scenario.apply_overrides`),
runs the nominal plant and the uncertainty set (:mod:`.robust`) in one call of the batch
kernel (:func:`flexarm.studies.runner.run_chunk` → :func:`flexarm.sim.batch.simulate_batch`),
evaluates the objective per run and aggregates it. Constraints (every run completed, time
at saturation ≤ S s, |final force error| ≤ P %) make a trial *infeasible*: its value is
``PENALTY`` plus the size of the violation (so CMA-ES still sees a slope), and the reasons
are recorded in the trial's user attributes.

Trials live in Optuna's RDB storage, ``DIR/tune.db`` (SQLite). The study's name is a hash
of everything that determines the trials, so the same command resumes the same study: the
completed trials are kept, a trial left running by a killed process is marked failed (the
baseline is enqueued again), and only the missing trials run.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from .expr import Objective
from .robust import aggregate
from .space import Param

__all__ = ["PENALTY", "TuneProblem", "evaluate", "open_study", "run_tune"]

PENALTY = 1e6
DB_NAME = "tune.db"
MAX_TRIALS = 1_000_000


@dataclass(frozen=True)
class TuneProblem:
    """Everything that determines the trials of a study."""

    base: Any                         # flexarm.io.scenario.Scenario
    params: tuple[Param, ...]
    objective: Objective
    variants: tuple                   # flexarm.studies.runner.Variant, nominal first
    robust: str = "worst"
    max_saturation: float | None = None
    max_force_error: float | None = None
    seed: int = 0
    baseline: dict = field(default_factory=dict)

    def key(self) -> str:
        from ..io.scenario import scenario_to_toml

        h = hashlib.sha256()
        head = {"params": [p.describe() for p in self.params], "objective": self.objective.text,
                "robust": self.robust, "max_saturation": self.max_saturation,
                "max_force_error": self.max_force_error, "seed": self.seed,
                "variants": [list(v.overrides) for v in self.variants]}
        h.update(json.dumps(head, sort_keys=True, default=str).encode())
        h.update(scenario_to_toml(self.base).encode())
        return h.hexdigest()[:16]

    @property
    def robust_runs(self) -> bool:
        return len(self.variants) > 1


def _overrides(values: dict) -> list[str]:
    from ..studies.sweep import format_value

    return [f"{k}={format_value(v)}" for k, v in values.items()]


def evaluate(problem: TuneProblem, values: dict, *, threads: int | None = None) -> dict:
    """One trial's gains through one batch: value, nominal and robust parts, feasibility."""
    from ..io.scenario import apply_overrides
    from ..sim.batch import METRIC_NAMES
    from ..studies.runner import run_chunk

    try:
        s = apply_overrides(problem.base, _overrides(values))
    except ParameterError as exc:
        return {"value": PENALTY * 10, "feasible": False, "nominal_value": float("nan"),
                "robust_value": float("nan"), "violations": [" ".join(str(exc).split())],
                "metrics": {}}
    df, _ = run_chunk(s, list(problem.variants), 0, threads=threads)
    valid = (df["status"] != "invalid").to_numpy()
    metrics = {k: df[k].to_numpy(dtype=float) for k in METRIC_NAMES}
    per_run = np.asarray(problem.objective.evaluate(metrics), dtype=float) * np.ones(len(df))
    nominal = float(per_run[0])
    robust = (aggregate(per_run[1:][valid[1:]], problem.robust) if problem.robust_runs
              else nominal)
    violations, excess = [], 0.0
    status = df["status"].to_numpy()
    bad = [str(df["label"].iloc[i]) for i in range(len(df)) if valid[i]
           and status[i] != "completed"]
    if not valid[0]:
        bad.insert(0, "nominal (invalid)")
    if bad:
        violations.append(f"{len(bad)} run(s) did not complete: {', '.join(bad[:5])}")
        excess += len(bad)
    ok = valid & (status == "completed")
    # the excess is summed over the runs (not the largest): a trial that loses contact at
    # fewer corners, or by less, scores better, so the sampler sees a slope even while every
    # trial is infeasible (the largest force error saturates at 100 % once contact is lost)
    if problem.max_saturation is not None and ok.any():
        sats = metrics["time_saturated_s"][ok]
        over = np.clip(sats - problem.max_saturation, 0.0, None)
        if np.any(over > 0):
            violations.append(f"time at saturation up to {float(np.nanmax(sats)):.3g} s > "
                              f"{problem.max_saturation:g} s in {int(np.sum(over > 0))} run(s)")
            excess += float(np.nansum(over)) / max(problem.max_saturation, 1e-3)
    if problem.max_force_error is not None and ok.any():
        errs = np.abs(metrics["force_error_final_pct"][ok])
        over = np.where(np.isfinite(errs), np.clip(errs - problem.max_force_error, 0.0, None),
                        100.0)
        if np.any(over > 0):
            violations.append(f"final force error up to {float(np.nanmax(errs)):.3g} % > "
                              f"{problem.max_force_error:g} % in {int(np.sum(over > 0))} run(s)")
            excess += float(np.sum(over)) / max(problem.max_force_error, 1e-3)
    value = robust if problem.robust_runs else nominal
    if not np.isfinite(value) and not violations:
        violations.append("the objective is not finite")
        excess += 1.0
    feasible = not violations
    if not feasible:
        value = PENALTY * (1.0 + min(float(excess), 1e4))
    return {"value": float(value), "feasible": feasible, "nominal_value": nominal,
            "robust_value": float(robust), "violations": violations,
            "metrics": {k: float(metrics[k][0]) for k in METRIC_NAMES}}


def _quiet_optuna():
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def open_study(problem: TuneProblem, directory: Path):
    """The study of ``problem`` in ``directory/tune.db`` (created or resumed)."""
    optuna = _quiet_optuna()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    url = f"sqlite:///{(directory / DB_NAME).resolve()}"
    storage = optuna.storages.RDBStorage(url)
    name = f"tune-{problem.key()}"
    others = [s.study_name for s in optuna.study.get_all_study_summaries(storage)
              if s.study_name != name]
    if others:
        raise ParameterError(f"-o {directory}: it holds another tuning study ({others[0]}: "
                             "a different scenario, space, objective or uncertainty set); "
                             "give another directory")
    x0 = {p.key: problem.baseline[p.key] for p in problem.params if p.kind != "categorical"}
    sampler = _sampler(optuna, x0, problem.seed)
    study = optuna.create_study(study_name=name, storage=storage, sampler=sampler,
                                direction="minimize", load_if_exists=True)
    _recover(study, problem)
    return study


def _sampler(optuna, x0: dict, seed: int):
    """CMA-ES centred on the scenario's own gains (``x0``; deprecated in Optuna 4.9, to go in
    6.0: without it, the centre of the space)."""
    import warnings

    kw = {"seed": seed, "n_startup_trials": 0, "warn_independent_sampling": False}
    if x0:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", FutureWarning)
                return optuna.samplers.CmaEsSampler(x0=x0, **kw)
        except TypeError:  # pragma: no cover - an Optuna without x0
            pass
    return optuna.samplers.CmaEsSampler(**kw)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _recover(study, problem: TuneProblem) -> None:
    """Fail the trials a dead process left running; make sure the baseline is (to be) run."""
    from optuna.trial import TrialState

    host = socket.gethostname()
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        pid, h = t.user_attrs.get("pid"), t.user_attrs.get("host")
        if pid is None or (h == host and not _alive(int(pid))):
            study._storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
    states = (TrialState.COMPLETE, TrialState.WAITING, TrialState.RUNNING)
    if not any(t.user_attrs.get("baseline") for t in study.get_trials(deepcopy=False,
                                                                       states=states)):
        study.enqueue_trial(dict(problem.baseline), user_attrs={"baseline": True})


def completed(study) -> list:
    from optuna.trial import TrialState

    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))


def run_tune(problem: TuneProblem, directory, trials: int, *,
             on_trial: Callable[[Any, int, int], None] | None = None,
             threads: int | None = None):
    """Run (or resume) the study until it holds ``trials`` completed trials; returns it."""
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) \
            or not 1 <= trials <= MAX_TRIALS:
        raise ParameterError(f"--trials {trials!r}: valid range 1 ≤ trials ≤ {MAX_TRIALS}")
    study = open_study(problem, directory)
    host, pid = socket.gethostname(), os.getpid()

    def objective(trial):
        trial.set_user_attr("pid", pid)
        trial.set_user_attr("host", host)
        values = {p.key: p.suggest(trial) for p in problem.params}
        out = evaluate(problem, values, threads=threads)
        for k in ("feasible", "nominal_value", "robust_value", "violations"):
            trial.set_user_attr(k, out[k])
        trial.set_user_attr("metrics", out["metrics"])
        return out["value"]

    while len(completed(study)) < trials:
        study.optimize(objective, n_trials=1, catch=())
        if on_trial is not None:
            on_trial(study, len(completed(study)), trials)
    return study
