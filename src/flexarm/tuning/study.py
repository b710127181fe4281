"""Run a tuning study: Optuna's CMA-ES over scenario keys, one batch of runs per trial.

A trial sets the searched keys on the design (:func:`flexarm.io.scenario.apply_overrides`),
runs the nominal plant and the uncertainty set (:mod:`.robust`) in one call of the batch
kernel (:func:`flexarm.studies.runner.run_chunk` → :func:`flexarm.sim.batch.simulate_batch`),
evaluates the objective per run and aggregates it. Constraints (every run completed, time
at saturation ≤ S s, |final force error| ≤ P %, nominal metrics no worse than with the
scenario's own gains) make a trial *infeasible*: its value is ``PENALTY`` plus the size of
the violation (so CMA-ES still sees a slope), and the reasons are recorded in the trial's
user attributes.

"No worse than the baseline" (``no_worse``, ``--no-worse e_p_deg,e_f_N``): the batch of a
trial also runs the scenario's own gains on the nominal plant (:func:`baseline_variant`,
the last run of the batch), and each named metric of the trial's nominal run must not
exceed that run's. Both come out of the same kernel call, so for the scenario's own gains
(trial 0) the two runs are equal bit for bit and the constraint holds with equality.

The objective may read the nominal run's metrics in every run (``nominal_<metric>``, e.g.
``free_tracking_error_max_deg + nominal_free_tracking_error_max_deg``), and each perturbed
run's value is divided by its variant's ``objective_scale`` (:data:`SCALE`, from
``--corners payload:0.7,…``) before the aggregate.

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
from ..studies.runner import Variant, run_chunk
from .expr import Objective, parse_objective
from .recipes import recipe as get_recipe
from .robust import AGGREGATES, SCALE, aggregate, uncertainty_set
from .space import Param, check_space, parse_param

__all__ = ["LOWER_IS_BETTER", "NOMINAL_PREFIX", "PENALTY", "TuneProblem", "baseline_variant",
           "check_no_worse", "evaluate", "objective_metrics", "open_study", "run_tune"]

PENALTY = 1e6
DB_NAME = "tune.db"
LOCK_NAME = "tune.lock"
MAX_WORKERS = 64
MAX_TRIALS = 1_000_000
#: an objective name ``nominal_<metric>`` is the nominal run's metric, in every run
NOMINAL_PREFIX = "nominal_"
#: the metrics ``no_worse`` accepts: the ones where smaller is better
LOWER_IS_BETTER = ("e_p_deg", "e_f_N", "rmse", "rmsv_V", "u_max_V", "time_saturated_s",
                   "n_separations", "free_tracking_error_max_deg", "force_error_last_max_N")
BASELINE_LABEL = "scenario's own gains, nominal plant"


def objective_metrics() -> tuple[str, ...]:
    """The names an objective may use: the kernel's metrics and ``nominal_<metric>``."""
    from ..sim.batch import METRIC_NAMES  # deferred: numba

    return (*METRIC_NAMES, *(NOMINAL_PREFIX + m for m in METRIC_NAMES))


def check_no_worse(names) -> tuple[str, ...]:
    """The ``--no-worse`` metrics, checked (one ParameterError naming the bad one)."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",")]
    out = []
    for n in (str(x).strip() for x in names):
        if n not in LOWER_IS_BETTER:
            raise ParameterError(f"--no-worse {n!r}: valid metrics (smaller is better) are "
                                 f"{', '.join(LOWER_IS_BETTER)}")
        if n not in out:
            out.append(n)
    return tuple(out)


#: the objective when none is given (a recipe's, else this)
DEFAULT_OBJECTIVE = "e_p_deg + e_f_N/20"


def make_problem(s, params, *, objective: str | None = None, dists=(),
                 robust_samples: int | None = None, corners=None, robust: str = "worst",
                 seed: int = 0, no_worse=(), max_saturation: float | None = None,
                 max_force_error: float | None = None, recipe: str | None = None) -> TuneProblem:
    """The :class:`TuneProblem` of ``flexarm tune`` and :func:`flexarm.tune`: ``params``
    the ``--param`` texts (``"controller.k_s=0.01:10:log"``), checked against the scenario
    ``s``; a ``recipe``'s options are defaults that the others override."""
    r = get_recipe(recipe) if recipe else {}
    if robust not in AGGREGATES:
        raise ParameterError(f"--robust {robust!r}: valid values are {', '.join(AGGREGATES)}")
    parsed = [parse_param(p) for p in (list(params or ()) or r.get("params", []))]
    baseline = check_space(s, parsed)
    obj = parse_objective(objective or r.get("objective", DEFAULT_OBJECTIVE), objective_metrics())
    variants = uncertainty_set(s, dists=list(dists or ()), samples=robust_samples, seed=seed,
                               corners=corners or r.get("corners"))
    if isinstance(no_worse, str):
        no_worse = [no_worse]
    names = [n for x in (list(no_worse or ()) or r.get("no_worse", [])) for n in x.split(",")
             if n.strip()]
    return TuneProblem(
        base=s, params=tuple(parsed), objective=obj, variants=tuple(variants), robust=robust,
        seed=seed, baseline=baseline, no_worse=check_no_worse(names),
        max_saturation=max_saturation if max_saturation is not None
        else r.get("max_saturation"),
        max_force_error=max_force_error if max_force_error is not None
        else r.get("max_force_error"))


def _design_key(key: str) -> str:
    # a plant key sets the design (plant and controller's model) as trial 0 does
    return "design." + key.removeprefix("plant.") if key.startswith("plant.") else key


def baseline_variant(baseline: dict):
    """The run of the scenario's own gains on the nominal plant, as a variant of any trial's
    scenario (its searched keys set back; ``plant.`` keys as ``design.``, both models)."""
    from ..io.scenario import format_value  # deferred: numba

    return Variant(overrides=tuple(f"{_design_key(k)}={format_value(v)}"
                                   for k, v in baseline.items()), label=BASELINE_LABEL)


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
    no_worse: tuple[str, ...] = ()    # nominal metrics ≤ the scenario's own gains'

    def key(self) -> str:
        from ..io.scenario import scenario_to_toml  # deferred: numba

        h = hashlib.sha256()
        head = {"params": [p.describe() for p in self.params], "objective": self.objective.text,
                "robust": self.robust, "max_saturation": self.max_saturation,
                "max_force_error": self.max_force_error, "seed": self.seed,
                "variants": [list(v.overrides) for v in self.variants]}
        scales = [v.params.get(SCALE) for v in self.variants]
        if any(x is not None for x in scales):  # absent: the key of a study before them
            head["scales"] = scales
        if self.no_worse:
            head["no_worse"] = list(self.no_worse)
        h.update(json.dumps(head, sort_keys=True, default=str).encode())
        h.update(scenario_to_toml(self.base).encode())
        return h.hexdigest()[:16]

    @property
    def robust_runs(self) -> bool:
        return len(self.variants) > 1


def _overrides(values: dict) -> list[str]:
    from ..io.scenario import format_value  # deferred: numba

    return [f"{k}={format_value(v)}" for k, v in values.items()]


def evaluate(problem: TuneProblem, values: dict, *, threads: int | None = None) -> dict:
    """One trial's gains through one batch: value, nominal and robust parts, feasibility."""
    from ..io.scenario import apply_overrides  # deferred: numba
    from ..sim.batch import METRIC_NAMES  # deferred: numba

    try:
        s = apply_overrides(problem.base, _overrides(values))
    except ParameterError as exc:
        return {"value": PENALTY * 10, "feasible": False, "nominal_value": float("nan"),
                "robust_value": float("nan"), "violations": [" ".join(str(exc).split())],
                "metrics": {}, "baseline_limits": {}}
    runs = list(problem.variants)
    if problem.no_worse:
        runs.append(baseline_variant(problem.baseline))
    df, _ = run_chunk(s, runs, 0, threads=threads)
    n = len(problem.variants)
    base_row = df.iloc[n:]
    df = df.iloc[:n]
    valid = (df["status"] != "invalid").to_numpy()
    metrics = {k: df[k].to_numpy(dtype=float) for k in METRIC_NAMES}
    names = {**metrics, **{NOMINAL_PREFIX + k: np.full(n, v[0]) for k, v in metrics.items()}}
    per_run = np.asarray(problem.objective.evaluate(names), dtype=float) * np.ones(n)
    scale = np.array([float(v.params.get(SCALE, 1.0)) for v in problem.variants])
    nominal = float(per_run[0])
    scaled = per_run / scale
    robust = (aggregate(scaled[1:][valid[1:]], problem.robust) if problem.robust_runs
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
    limits = {}
    if problem.no_worse:
        b_ok = str(base_row["status"].iloc[0]) == "completed"
        for k in problem.no_worse:
            lim, got = float(base_row[k].iloc[0]), float(metrics[k][0])
            limits[k] = lim
            if not b_ok or not np.isfinite(lim):
                continue  # the baseline itself gives no limit: nothing to be worse than
            if not np.isfinite(got) or got > lim:
                violations.append(f"nominal {k} = {got:.4g} > {lim:.4g} (scenario's own gains)")
                excess += ((got - lim) / max(abs(lim), 1e-9) if np.isfinite(got) else 1.0)
    value = robust if problem.robust_runs else nominal
    if not np.isfinite(value) and not violations:
        violations.append("the objective is not finite")
        excess += 1.0
    feasible = not violations
    if not feasible:
        value = PENALTY * (1.0 + min(float(excess), 1e4))
    return {"value": float(value), "feasible": feasible, "nominal_value": nominal,
            "robust_value": float(robust), "violations": violations,
            "metrics": {k: float(metrics[k][0]) for k in METRIC_NAMES},
            "baseline_limits": limits}


def _quiet_optuna():
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def _lock(directory: Path):
    """The study's lock (``tune.lock``): opening, recovering and claiming a trial slot are
    done under it, so several worker processes neither enqueue the baseline twice nor run
    more trials than asked."""
    from filelock import FileLock

    return FileLock(str(Path(directory) / LOCK_NAME), timeout=600)


def open_study(problem: TuneProblem, directory: Path, *, worker: int = 0):
    """The study of ``problem`` in ``directory/tune.db`` (created or resumed).

    ``worker`` > 0 seeds the sampler with ``seed + worker`` (workers sharing one study must
    not propose the same points)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    with _lock(directory):
        return _open(problem, directory, worker)


def _open(problem: TuneProblem, directory: Path, worker: int):
    optuna = _quiet_optuna()
    url = f"sqlite:///{(directory / DB_NAME).resolve()}"
    # several processes on one SQLite file: wait for a writer instead of failing at once
    name = f"tune-{problem.key()}"
    try:
        storage = optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": 60}})
        others = [s.study_name for s in optuna.study.get_all_study_summaries(storage)
                  if s.study_name != name]
    except Exception as exc:  # sqlalchemy's DatabaseError and the like: a file not ours
        if "DatabaseError" not in type(exc).__name__ and "database" not in str(exc).lower():
            raise
        first = " ".join(str(getattr(exc, "orig", exc)).split())[:160]
        raise ParameterError(f"{directory / DB_NAME}: not a readable tuning database "
                             f"({first}); delete it to start the tuning again, or give "
                             "another directory (-o)") from None
    if others:
        raise ParameterError(f"-o {directory}: it holds another tuning study ({others[0]}: "
                             "a different scenario, space, objective or uncertainty set); "
                             "give another directory")
    x0 = {p.key: problem.baseline[p.key] for p in problem.params if p.kind != "categorical"}
    sampler = _sampler(optuna, x0, problem.seed + worker)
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
             threads: int | None = None, workers: int = 1):
    """Run (or resume) the study until it holds ``trials`` completed trials; returns it.

    ``workers`` > 1 runs that many processes on the one storage (``spawn``ed; each with
    ``threads`` numba threads, default the cores shared out) and waits for them, calling
    ``on_trial`` as trials complete. Each process claims a trial under the study's lock only
    while fewer than ``trials`` are complete or running, so the study ends with exactly
    ``trials`` completed ones (unless one fails).
    """
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) \
            or not 1 <= trials <= MAX_TRIALS:
        raise ParameterError(f"--trials {trials!r}: valid range 1 ≤ trials ≤ {MAX_TRIALS}")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) \
            or not 1 <= workers <= MAX_WORKERS:
        raise ParameterError(f"--workers {workers!r}: valid range 1 ≤ workers ≤ {MAX_WORKERS}")
    study = open_study(problem, directory)
    if workers == 1:
        _work(problem, Path(directory), trials, threads, 0, on_trial, study)
        _settle(problem, Path(directory), trials, threads, on_trial, study)
        return study
    import multiprocessing as mp
    import time

    if threads is None:
        threads = max(1, (os.cpu_count() or 1) // workers)
    ctx = mp.get_context("spawn")  # no fork of numba's threads
    procs = [ctx.Process(target=_worker_main, name=f"flexarm-tune-{i}",
                         args=(problem, str(directory), trials, threads, i))
             for i in range(workers)]
    for p in procs:
        p.start()
    try:
        done = -1
        while any(p.is_alive() for p in procs):
            n = len(completed(study))
            if on_trial is not None and n != done:
                on_trial(study, n, trials)
                done = n
            time.sleep(0.25)
    finally:
        for p in procs:
            p.join()
    bad = [p.exitcode for p in procs if p.exitcode != 0]
    if bad:
        raise RuntimeError(f"{len(bad)} of {workers} tuning workers failed (exit codes {bad})")
    if on_trial is not None:
        on_trial(study, len(completed(study)), trials)
    return study


def _settle(problem, directory: Path, trials: int, threads, on_trial, study) -> None:
    """Wait for the trials other processes on the same study still run (a second ``flexarm
    tune`` on the same ``-o``), so every process reports the same finished study; a trial
    whose process died is failed (:func:`_recover`) and its slot run here."""
    import time

    from optuna.trial import TrialState

    while True:
        running = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
        if not running:
            return
        time.sleep(0.25)
        with _lock(directory):
            _recover(study, problem)
        if on_trial is not None:
            on_trial(study, len(completed(study)), trials)
        _work(problem, directory, trials, threads, 0, on_trial, study)


def _worker_main(problem, directory: str, trials: int, threads, worker: int) -> None:
    """A worker process: its own sampler seed, the shared storage."""
    _work(problem, Path(directory), trials, threads, worker, None,
          open_study(problem, directory, worker=worker))


def _claim(study, directory: Path, trials: int):
    """A new trial (``study.ask()``) if fewer than ``trials`` are complete or running, else None."""
    from optuna.trial import TrialState

    with _lock(directory):
        n = len(study.get_trials(deepcopy=False,
                                 states=(TrialState.COMPLETE, TrialState.RUNNING)))
        if n >= trials:
            return None
        trial = study.ask()
        # whose it is, before the lock goes: another process's _recover reads it
        trial.set_user_attr("pid", os.getpid())
        trial.set_user_attr("host", socket.gethostname())
        return trial


def _work(problem, directory: Path, trials: int, threads, worker: int, on_trial, study) -> None:
    from optuna.trial import TrialState

    while True:
        trial = _claim(study, directory, trials)
        if trial is None:
            return
        try:
            trial.set_user_attr("worker", worker)
            values = {p.key: p.suggest(trial) for p in problem.params}
            out = evaluate(problem, values, threads=threads)
            for k in ("feasible", "nominal_value", "robust_value", "violations",
                      "baseline_limits"):
                trial.set_user_attr(k, out.get(k))
            trial.set_user_attr("metrics", out["metrics"])
        except BaseException:
            study.tell(trial, state=TrialState.FAIL)
            raise
        study.tell(trial, out["value"])
        if on_trial is not None:
            on_trial(study, len(completed(study)), trials)
