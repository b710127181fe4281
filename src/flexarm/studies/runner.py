"""Running a study: chunks of variants in the compiled batch kernel, locally or on Dask.

A study is a base :class:`~flexarm.io.scenario.Scenario` and a list of
:class:`Variant` s, each a list of ``key.path=value`` overrides (as ``flexarm run
--set``, applied with :func:`flexarm.io.design.perturb`: a ``plant.`` key changes the true
plant and the controller keeps the base's model; ``design.`` changes both). The variants are cut
into chunks; each chunk is one call of :func:`flexarm.sim.batch.simulate_batch` (all
cores through numba's ``prange`` locally, or one serial batch per Dask worker thread).

Files (when an output directory is given), each written whole (a temporary file in the
same directory, then :func:`os.replace`):

``manifest.json``           what the study is: its key (a hash of the resolved config),
                            size, chunking, the config itself, the flexarm version and the
                            hash of its sources (a study is only resumed by the same code)
``parts/part-NNNNN.parquet`` one row per run of chunk NNNNN (parameters, seed, metrics, status)
``traces/part-NNNNN.nc``     the chunk's full traces (NetCDF), when traces are asked for
``runs.parquet``            all rows, ordered by run, once every chunk is done
``summary.json``            metric statistics, worst cases, fractions diverged/saturated

A study killed at any point and started again with the same command finds the manifest
with the same key, keeps the finished parts and runs only the missing chunks; the final
table is the same as an uninterrupted run's. A run that diverges or fails is a row with
its status, never an exception of the study; a variant whose overrides are out of range
is a row with status ``"invalid"`` and the error message.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_write
from ..errors import ParameterError
from ..sim.status import Status

__all__ = [
    "DEFAULT_CHUNK_SIZE", "TRACE_SIGNALS", "StudyPlan", "StudyResult", "Variant",
    "atomic_write", "read_table", "run_chunk", "run_plan", "summarize",
]

DEFAULT_CHUNK_SIZE = 32
MANIFEST = "manifest.json"
TABLE = "runs.parquet"
SUMMARY = "summary.json"
#: signals kept in traces (SI, as in :data:`flexarm.sim.kernel.SIGNALS`), then internals
TRACE_SIGNALS = ("motor_angle", "tip_angle", "contact_angle", "contact_force",
                 "coupling_torque", "command_voltage", "applied_voltage", "contact")
TRACE_INTERNALS = ("theta_d", "sigma", "lambda_hat", "K_P", "K_I", "K_D")
STATUSES = tuple(s.value for s in Status)


@dataclass(frozen=True)
class Variant:
    """One run of a study: overrides of the base scenario and what to record about it.

    ``params`` are the table's parameter columns (key path → value, the value actually
    set); ``seed``/``sample`` identify a Monte Carlo sample (root entropy and spawn key
    of :class:`numpy.random.SeedSequence`), ``None`` elsewhere.
    """

    overrides: tuple[str, ...]
    params: dict[str, Any] = field(default_factory=dict)
    seed: int | None = None
    sample: int | None = None
    label: str = ""


@dataclass(frozen=True)
class StudyPlan:
    """A base scenario, its variants and how to cut them into chunks."""

    kind: str                     # "sweep", "mc" or "paper"
    name: str
    base: Any                     # flexarm.io.scenario.Scenario
    variants: tuple[Variant, ...]
    config: dict = field(default_factory=dict)   # JSON-able description (in the manifest)
    chunk_size: int = DEFAULT_CHUNK_SIZE
    traces: bool = False

    def __post_init__(self):
        if not self.variants:
            raise ParameterError(f"study {self.name!r}: no runs (the study has 0 variants)")
        if not (isinstance(self.chunk_size, int) and 1 <= self.chunk_size <= 100_000):
            raise ParameterError(f"chunk_size = {self.chunk_size!r}: valid range "
                                 "1 ≤ chunk_size ≤ 100000")

    @property
    def n_chunks(self) -> int:
        return math.ceil(len(self.variants) / self.chunk_size)

    def chunk(self, i: int) -> tuple[int, tuple[Variant, ...]]:
        """(index of the first run, variants) of chunk i."""
        start = i * self.chunk_size
        return start, self.variants[start:start + self.chunk_size]

    def key(self) -> str:
        """Hash of everything that determines the results and the file layout."""
        from .. import __version__
        from ..io.scenario import scenario_to_toml

        h = hashlib.sha256()
        head = {"kind": self.kind, "name": self.name, "chunk_size": self.chunk_size,
                "traces": self.traces, "n": len(self.variants), "flexarm": __version__,
                "config": self.config}
        h.update(json.dumps(head, sort_keys=True, default=str).encode())
        h.update(scenario_to_toml(self.base).encode())
        for v in self.variants:
            h.update(json.dumps([v.overrides, v.seed, v.sample, v.label]).encode())
        return h.hexdigest()[:20]


@dataclass
class StudyResult:
    """The outcome of :func:`run_plan`: the table (one row per run) and, if asked, traces."""

    plan: StudyPlan
    table: Any                        # pandas.DataFrame, ordered by run
    traces: Any = None                # xarray.Dataset (run, time) or None
    directory: Path | None = None
    resumed_chunks: int = 0           # chunks found finished on disk
    computed_chunks: int = 0

    def summary(self, **kw) -> dict:
        from ..io.design import controller_model

        return {**summarize(self.table, **kw),
                "controller_model": controller_model(self.plan.base)}


# --------------------------------------------------------------------------- files
def _write_json(path: Path, data) -> None:
    def write(tmp):
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n",
                       encoding="utf-8")
    atomic_write(path, write)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _write_parquet(path: Path, df) -> None:
    atomic_write(path, lambda tmp: df.to_parquet(tmp, index=False))


def _write_netcdf(path: Path, ds) -> None:
    from .._atomic import write_bytes

    write_bytes(path, ds.to_netcdf(engine="h5netcdf"))  # built in memory (see write_bytes)


def read_table(directory) -> Any:
    """The table of a study directory: ``runs.parquet``, or the finished parts so far."""
    import pandas as pd

    directory = Path(directory)
    final = directory / TABLE
    if final.is_file():
        return pd.read_parquet(final)
    parts = sorted((directory / "parts").glob("part-*.parquet"))
    if not parts:
        raise ParameterError(f"{directory}: no study results here (no {TABLE}, no parts/)")
    return pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True).sort_values(
        "run", ignore_index=True)


# --------------------------------------------------------------------------- one chunk
def _settings_key(s) -> str:
    """Runs batched together share sampling, metric windows and the plant's state layout."""
    beam = s.plant.beam.model_dump() if s.plant.link_model == "beam" and s.plant.beam else None
    return json.dumps([s.sim.model_dump(), s.metrics.model_dump(), s.plant.link_model, beam],
                      sort_keys=True)


def _columns(df):
    """Uniform column types, so every part file has the same schema."""
    import pandas as pd

    for col in df.columns:
        if df[col].dtype == object:
            values = [v for v in df[col] if v is not None]
            if values and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                              for v in values):
                df[col] = pd.to_numeric(df[col], errors="coerce").astype("float64")
            elif values and all(isinstance(v, bool) for v in values):
                df[col] = df[col].astype(bool)
            else:
                df[col] = df[col].map(lambda v: None if v is None else str(v))
    return df


def run_chunk(base, variants: Sequence[Variant], start: int, *, parallel: bool = True,
              threads: int | None = None, traces: bool = False):
    """Run variants ``start, start+1, …`` of a study; returns (DataFrame, traces or None).

    This is the unit of work of a study (a Dask task): self-contained, deterministic,
    its rows independent of how the study was cut into chunks.
    """
    import pandas as pd

    from ..io.design import perturb
    from ..sim.batch import METRIC_NAMES, simulate_batch

    scenarios: list = []
    messages: list[str] = []
    for v in variants:
        try:
            # the true plant is perturbed, the controller keeps its model (flexarm.io.design)
            s = perturb(base, v.overrides) if v.overrides else base
            _check_substeps(s)  # a model too stiff to integrate is an invalid row
            scenarios.append(s)
            messages.append("")
        except ParameterError as exc:
            scenarios.append(None)
            messages.append(" ".join(str(exc).split()))
    n = len(variants)
    metrics = {k: np.full(n, np.nan) for k in METRIC_NAMES}
    status = np.array(["invalid"] * n, dtype=object)
    failure = np.full(n, np.nan)
    groups: dict[str, list[int]] = {}
    for i, s in enumerate(scenarios):
        if s is not None:
            groups.setdefault(_settings_key(s), []).append(i)
    for idx in groups.values():
        first = scenarios[idx[0]]
        batch = simulate_batch([scenarios[i].plant for i in idx],
                               [scenarios[i].controller for i in idx], first.sim,
                               metric_windows=(first.metrics.t_c, first.metrics.t_p),
                               parallel=parallel, threads=threads)
        for j, i in enumerate(idx):
            for k in METRIC_NAMES:
                metrics[k][i] = batch.metrics[k][j]
            status[i] = str(batch.status[j])
            failure[i] = batch.failure_time[j]
    rows = []
    for i, v in enumerate(variants):
        row = {"run": start + i, "label": v.label}
        row.update(v.params)
        row["seed"] = -1 if v.seed is None else int(v.seed)
        row["sample"] = -1 if v.sample is None else int(v.sample)
        rows.append(row)
    df = pd.DataFrame(rows)
    for k in METRIC_NAMES:
        df[k] = metrics[k].astype(float)
    df["status"] = status.astype(str)
    df["failure_time_s"] = failure
    df["message"] = messages
    _verdict_columns(df, scenarios, metrics, status)
    df = _columns(df)
    tr = _chunk_traces(scenarios, start) if traces else None
    return df, tr


def _check_substeps(s) -> None:
    """ParameterError when the automatic sub-steps of ``s`` exceed the cap (flexarm.sim.cost)."""
    from ..plant.model import plant_vector
    from ..sim.engine import choose_substeps

    choose_substeps(plant_vector(s.plant), s.sim)


def _verdict_columns(df, scenarios, metrics, status) -> None:
    """The task verdicts of each row (:mod:`flexarm.analysis.verdict`; the force at t_f:
    the kernel keeps no traces), one boolean column each, and the failures as text."""
    from ..analysis.verdict import VERDICT_COLUMNS, verdict_from_metrics

    cols = {c: [] for c in VERDICT_COLUMNS}
    failures = []
    for i, s in enumerate(scenarios):
        if s is None:
            for c in VERDICT_COLUMNS:
                cols[c].append(False)
            failures.append("invalid")
            continue
        v = verdict_from_metrics({**{k: a[i] for k, a in metrics.items()},
                                  "status": str(status[i])}, s)
        for c, ok in v.columns().items():
            cols[c].append(bool(ok))
        failures.append("; ".join(v.failures))
    for c in VERDICT_COLUMNS:
        df[c] = np.array(cols[c], dtype=bool)
    df["verdict_failures"] = failures


def _chunk_traces(scenarios, start: int):
    """Full traces of the valid runs of a chunk (single runs of the compiled kernel)."""
    import xarray as xr

    from ..io.scenario import run_scenario

    from ..sim.cost import check_log_memory

    valid = [s for s in scenarios if s is not None]
    if valid:  # the chunk's traces are held together: refuse before running any
        check_log_memory(valid[0].sim, valid[0].controller, runs=len(valid))
    runs, data = [], {}
    n_time = None
    time_axis = None
    for i, s in enumerate(scenarios):
        if s is None:
            continue
        if n_time is None:
            n_time = s.sim.n_ticks + 1
            time_axis = np.arange(n_time) * s.sim.sample_time
        r = run_scenario(s)
        runs.append(start + i)
        for name in TRACE_SIGNALS + TRACE_INTERNALS:
            col = np.full(n_time, np.nan)
            values = np.asarray(r[name], dtype=float)[:n_time]
            col[: values.shape[0]] = values
            data.setdefault(name, []).append(col)
    if not runs:
        return None
    from ..sim.kernel import SIGNALS

    units = {n: u for n, u, _ in SIGNALS}
    units.update({"theta_d": "rad", "sigma": "rad/s", "lambda_hat": "1"})
    ds = xr.Dataset(
        {name: (("run", "time"), np.stack(cols), {"units": units.get(name, "")})
         for name, cols in data.items()},
        coords={"run": ("run", np.array(runs, dtype=np.int64)),
                "time": ("time", time_axis, {"units": "s"})})
    return ds


# --------------------------------------------------------------------------- progress
class _Progress:
    """A rich progress bar (runs done, rate, time left); silent when not on a terminal."""

    def __init__(self, total: int, done: int, enabled: bool, title: str):
        self.enabled = enabled and sys.stdout.isatty()
        self._p = None
        if not self.enabled:
            return
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._p = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                           TextColumn("runs"),
                           TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                           TextColumn("left"), TimeRemainingColumn())
        self._p.start()
        self._t0 = time.perf_counter()
        self._done0 = done
        self._task = self._p.add_task(title, total=total, completed=done, rate="")

    def advance(self, n: int, done: int) -> None:
        if self._p is None:
            return
        dt = time.perf_counter() - self._t0
        rate = (done - self._done0) / dt if dt > 0 else 0.0
        self._p.update(self._task, advance=n, rate=f"{rate:,.1f} runs/s")

    def close(self) -> None:
        if self._p is not None:
            self._p.stop()


# --------------------------------------------------------------------------- the study
def _manifest(plan: StudyPlan, key: str) -> dict:
    from .. import __version__

    return {"key": key, "code": _code_hash(), "kind": plan.kind, "name": plan.name,
            "n_runs": len(plan.variants),
            "n_chunks": plan.n_chunks, "chunk_size": plan.chunk_size, "traces": plan.traces,
            "config": plan.config, "base_scenario": plan.base.name,
            "flexarm_version": __version__}


def _code_hash() -> str:
    """Hash of flexarm's sources (the one naming the numba cache): the code that ran."""
    from .._jit import source_hash

    return source_hash()


def _open_directory(plan: StudyPlan, directory: Path, key: str) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / MANIFEST
    if path.is_file():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ParameterError(f"{path}: unreadable study manifest ({exc}); remove the "
                                 "directory or choose another output directory") from None
        if old.get("key") != key:
            raise ParameterError(
                f"output directory {str(directory)!r} holds another study (key "
                f"{old.get('key')!r}, {old.get('kind')} {old.get('name')!r}, "
                f"{old.get('n_runs')} runs); this one has key {key!r}: choose another "
                "output directory (-o) or delete that one")
        if old.get("code") != _code_hash():
            raise ParameterError(
                f"output directory {str(directory)!r} holds this study started with other "
                f"flexarm code (source hash {old.get('code')!r}, now {_code_hash()!r}): "
                "resuming would mix results of two code versions; delete the directory or "
                "choose another output directory (-o)")
    else:
        _write_json(path, _manifest(plan, key))
    (directory / "parts").mkdir(exist_ok=True)
    if plan.traces:
        (directory / "traces").mkdir(exist_ok=True)


def _part_paths(directory: Path, i: int) -> tuple[Path, Path]:
    return (directory / "parts" / f"part-{i:05d}.parquet",
            directory / "traces" / f"part-{i:05d}.nc")


def _connect(scheduler, workers: int | None):
    """(client, cleanup) for a scheduler address, ``"local"`` or a distributed.Client."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ParameterError(
            f"scheduler = {scheduler!r} needs Dask: pip install 'flexarm[dask]' "
            "(dask[distributed])") from None
    if isinstance(scheduler, Client):
        return scheduler, lambda: None
    if scheduler == "local":
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)

        def cleanup():
            client.close()
            cluster.close()
        return client, cleanup
    if not isinstance(scheduler, str) or not scheduler:
        raise ParameterError(f"scheduler = {scheduler!r}: give a Dask scheduler address "
                             "(tcp://host:8786), 'local', or a distributed.Client")
    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(f"scheduler = {scheduler!r}: cannot connect to a Dask scheduler "
                             f"there ({exc}); give tcp://host:port or 'local'") from None
    return client, client.close


def run_plan(plan: StudyPlan, *, directory=None, workers: int | None = None,
             scheduler=None, progress: bool = False) -> StudyResult:
    """Run (or finish) a study; returns its table, ordered by run.

    Parameters
    ----------
    plan : StudyPlan
        The base scenario and its variants.
    directory : path, optional
        Where the study's files go (see the module docstring). Without it nothing is
        written and nothing can be resumed.
    workers : int, optional
        Local: numba threads of each batch (default all cores). With ``scheduler="local"``:
        the number of Dask worker processes (default the number of cores).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address, ``"local"`` (a LocalCluster) or a client; each chunk is
        one task running a serial compiled batch. Results are the same bit for bit.
    progress : bool
        Show a progress bar (only when stdout is a terminal).
    """
    try:
        import pandas as pd
        import pyarrow  # noqa: F401  (Parquet)
    except ImportError as exc:
        raise ImportError(f"studies need pandas and pyarrow ({exc}), core dependencies "
                          "of flexarm: reinstall it (pip install flexarm)") from None

    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ParameterError(f"workers = {workers!r}: valid range workers ≥ 1")
    directory = Path(directory) if directory is not None else None
    key = plan.key()
    # connect first: a bad scheduler is bad input, and leaves no files behind
    client, cleanup = _connect(scheduler, workers) if scheduler is not None else (None, None)
    try:
        if directory is None:
            return _run(plan, key, directory, workers, client, progress, pd)
        from .lock import study_lock

        with study_lock(directory):  # one process per study directory
            return _run(plan, key, directory, workers, client, progress, pd)
    finally:
        if cleanup is not None:
            cleanup()


def _run(plan: StudyPlan, key: str, directory: Path | None, workers, client, progress, pd):
    parts: dict[int, Any] = {}
    traces: dict[int, Any] = {}
    if directory is not None:
        _open_directory(plan, directory, key)
        for i in range(plan.n_chunks):
            pq, nc = _part_paths(directory, i)
            if pq.is_file() and (not plan.traces or nc.is_file() or _no_valid_runs(pq)):
                parts[i] = pd.read_parquet(pq)
                if plan.traces and nc.is_file():
                    traces[i] = _read_netcdf(nc)
    resumed = len(parts)
    todo = [i for i in range(plan.n_chunks) if i not in parts]
    done_runs = sum(len(p) for p in parts.values())
    bar = _Progress(len(plan.variants), done_runs, progress, f"{plan.kind} {plan.name}")

    def finish(i, df, tr):
        nonlocal done_runs
        if directory is not None:
            pq, nc = _part_paths(directory, i)
            if tr is not None:
                _write_netcdf(nc, tr)  # traces first: a part file means the chunk is whole
            _write_parquet(pq, df)
        parts[i] = df
        if tr is not None:
            traces[i] = tr
        done_runs += len(df)
        bar.advance(len(df), done_runs)

    try:
        if todo and client is not None:
            from distributed import as_completed

            base = client.scatter(plan.base, broadcast=True)
            futures = {}
            for i in todo:
                start, vs = plan.chunk(i)
                fut = client.submit(run_chunk, base, vs, start, parallel=False,
                                    traces=plan.traces, key=f"flexarm-{key}-chunk-{i}",
                                    pure=False)
                futures[fut] = i
            for fut in as_completed(list(futures)):
                df, tr = fut.result()
                finish(futures[fut], df, tr)
        else:
            for i in todo:
                start, vs = plan.chunk(i)
                df, tr = run_chunk(plan.base, vs, start, parallel=True, threads=workers,
                                   traces=plan.traces)
                finish(i, df, tr)
    finally:
        bar.close()

    table = pd.concat([parts[i] for i in range(plan.n_chunks)], ignore_index=True)
    table = table.sort_values("run", ignore_index=True)
    ds = None
    if plan.traces and traces:
        import xarray as xr

        ds = xr.concat([traces[i] for i in sorted(traces)], dim="run")
    if directory is not None:
        _write_parquet(directory / TABLE, table)
    result = StudyResult(plan=plan, table=table, traces=ds, directory=directory,
                         resumed_chunks=resumed, computed_chunks=len(todo))
    if directory is not None:
        _write_json(directory / SUMMARY, result.summary())
    return result


def _no_valid_runs(pq: Path) -> bool:
    import pandas as pd

    return bool((pd.read_parquet(pq, columns=["status"])["status"] == "invalid").all())


def _read_netcdf(path: Path):
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


# --------------------------------------------------------------------------- summary
SUMMARY_METRICS = ("e_p_deg", "e_f_N", "rmse", "rmsv_V", "u_max_V", "time_saturated_s",
                   "force_error_final_pct", "free_tracking_error_max_deg", "lambda_hat_final")


def summarize(table, *, metrics: Sequence[str] = SUMMARY_METRICS, worst_by: str = "rmse",
              n_worst: int = 5) -> dict:
    """Metric statistics over completed runs, the worst runs, fractions by outcome.

    ``saturated`` is the fraction of completed runs whose command reached ±u_sat at
    least once (``time_saturated_s > 0``). Worst cases are the completed runs with the
    largest ``worst_by``; diverged/failed/invalid runs are listed separately by run.
    """
    n = len(table)
    if worst_by not in table.columns:
        raise ParameterError(f"worst_by = {worst_by!r}: not a column of the table; "
                             f"valid: {', '.join(metrics)}")
    status = table["status"].astype(str)
    ok = table[status == "completed"]
    out: dict[str, Any] = {"n_runs": n}
    out["fractions"] = {s: (float((status == s).sum()) / n if n else 0.0) for s in STATUSES}
    out["fractions"]["saturated"] = (float((ok["time_saturated_s"] > 0).sum()) / len(ok)
                                     if len(ok) else 0.0)
    stats = {}
    for m in metrics:
        if m not in ok.columns:
            continue
        v = ok[m].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            stats[m] = None
            continue
        q = np.percentile(v, [5, 50, 95])
        stats[m] = {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
                    "min": float(v.min()), "p5": float(q[0]), "median": float(q[1]),
                    "p95": float(q[2]), "max": float(v.max()), "n": int(v.size)}
    out["metrics"] = stats
    from ..analysis.verdict import summary_fractions

    # fraction of all runs passing each task verdict (invalid and failed runs count as failed)
    out["verdicts"] = summary_fractions(table)
    param_cols = [c for c in table.columns if "." in c]
    worst = ok.sort_values(worst_by, ascending=False).head(n_worst)
    out["worst"] = {"by": worst_by, "runs": [
        {"run": int(r["run"]), worst_by: float(r[worst_by]),
         **{c: _plain(r[c]) for c in param_cols}, "seed": int(r["seed"]),
         "sample": int(r["sample"])} for _, r in worst.iterrows()]}
    bad = table[status != "completed"]
    out["not_completed"] = [
        {"run": int(r["run"]), "status": str(r["status"]),
         "failure_time_s": _plain(r["failure_time_s"]), "message": str(r["message"]),
         **{c: _plain(r[c]) for c in param_cols}} for _, r in bad.head(50).iterrows()]
    return out


def _plain(v):
    if isinstance(v, (np.floating, float)):
        v = float(v)
        return v if math.isfinite(v) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v
