"""Running a study: chunks of variants in the compiled batch kernel, locally or on Dask.

A study is a base :class:`~flexarm.io.scenario.Scenario` and a list of
:class:`Variant` s, each a list of ``key.path=value`` overrides (as ``flexarm run
--set``, applied with :func:`flexarm.io.perturber.perturb`: a ``plant.`` key changes the true
plant and the controller keeps the base's model; ``design.`` changes both). The variants are cut
into chunks; each chunk is one call of :func:`flexarm.sim.batch.simulate_batch` (all
cores through numba's ``prange`` locally, or one serial batch per Dask worker thread).

Files (when an output directory is given), each written whole (a temporary file in the
same directory, then :func:`os.replace`):

``manifest.json``           what the study is: its key (a hash of the resolved config),
                            size, chunking, the config itself, the flexarm version and the
                            hash of its sources (a study is only resumed by the same code)
``parts/part-NNNNN.parquet`` one row per run of chunk NNNNN (parameters, seed, metrics, status)
``parts/part-NNNNN.json``    the part's record, written just before it (after its traces):
                            rows, runs, columns and types, SHA-256 of the part (and traces)
``traces/part-NNNNN.nc``     the chunk's full traces (NetCDF), when traces are asked for
``runs.parquet``            all rows, ordered by run, once every chunk is done
``summary.json``            metric statistics, worst cases, fractions diverged/saturated

A study killed at any point and started again with the same command finds the manifest
with the same key, keeps the finished parts and runs only the missing chunks; the final
table is the same as an uninterrupted run's. Every part is checked against its record and
the plan before it is kept (readable, the SHA-256 it was written with, its schema, its row
count and runs); a damaged part (truncated, another schema, wrong rows, no record) is
recomputed, and one line on stderr says which and why. A run that diverges or fails is a row with
its status, never an exception of the study; a variant whose overrides are out of range
is a row with status ``"invalid"`` and the error message.
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from .._atomic import atomic_write, write_bytes
from ..errors import ParameterError

from .chunk import chunk_table, chunk_traces, prepare_chunk, run_chunk, run_kernels
from .lock import study_lock
from .plan import (  # noqa: F401
    MANIFEST,
    STATUSES,
    SUMMARY,
    StudyPlan,
    StudyResult,
    TABLE,
    TRACE_INTERNALS,
    TRACE_SIGNALS,
    Variant,
)
from .summary import SUMMARY_METRICS, summarize  # noqa: F401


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

def read_table(directory) -> Any:
    """The table of a study directory: ``runs.parquet``, or the finished parts so far."""
    import pandas as pd

    directory = Path(directory)
    final = directory / TABLE
    if final.is_file():
        return _read_parquet(final, pd)
    parts = sorted((directory / "parts").glob("part-*.parquet"))
    if not parts:
        raise ParameterError(f"{directory}: no study results here (no {TABLE}, no parts/)")
    return pd.concat([_read_parquet(p, pd) for p in parts], ignore_index=True).sort_values(
        "run", ignore_index=True)


def _read_parquet(path: Path, pd):
    """A study's Parquet file, or a ParameterError naming it (a truncated or foreign file
    is bad input: pyarrow raises several kinds on one)."""
    try:
        return pd.read_parquet(path)
    except (OSError, ValueError, TypeError) as exc:  # ArrowInvalid is a ValueError
        raise ParameterError(f"{path}: not a readable Parquet table ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())[:160]})") from None


#: the most workers a study takes: numba threads (clamped to the cores) or, with
#: ``--scheduler local``, that many worker processes (like ``mc -n``, a count is capped)
MAX_WORKERS = 256


def _in_notebook() -> bool:
    if "ipykernel" not in sys.modules:  # not a Jupyter kernel: rich is not even imported
        return False
    from rich.console import Console

    return Console().is_jupyter


class _Progress:
    """A rich progress bar (runs done, rate, time left) on a terminal or in a Jupyter
    notebook; silent elsewhere (a pipe, a log file)."""

    def __init__(self, total: int, done: int, enabled: bool, title: str):
        self.enabled = enabled and (sys.stdout.isatty() or _in_notebook())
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

def _manifest(plan: StudyPlan, key: str) -> dict:
    from ..io.scenario import scenario_to_toml  # deferred: numba

    return {"key": key, "code": _code_hash(), "kind": plan.kind, "name": plan.name,
            "n_runs": len(plan.variants),
            "n_chunks": plan.n_chunks, "chunk_size": plan.chunk_size, "traces": plan.traces,
            "config": plan.config, "base_scenario": plan.base.name,
            "base_scenario_toml": scenario_to_toml(plan.base),  # for figures' stamps
            "flexarm_version": __version__}

def _code_hash() -> str:
    """Hash of flexarm's sources (the one naming the numba cache): the code that ran."""
    from .._jit import source_hash  # deferred: numba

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

def _record_path(directory: Path, i: int) -> Path:
    return directory / "parts" / f"part-{i:05d}.json"

def _schema(df) -> list[list[str]]:
    return [[str(c), str(t)] for c, t in df.dtypes.items()]

def _sha256(data: bytes) -> str:
    import hashlib

    return hashlib.sha256(data).hexdigest()

def _write_part(directory: Path, i: int, start: int, df, tr) -> None:
    """The chunk's traces, its record, then its part file (whose presence marks it whole)."""
    import io

    pq, nc = _part_paths(directory, i)
    record = {"rows": len(df), "first_run": start, "columns": _schema(df)}
    if tr is not None:
        data = bytes(tr.to_netcdf(engine="h5netcdf"))
        write_bytes(nc, data)
        record["traces_sha256"] = _sha256(data)
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    data = buf.getvalue()
    record["sha256"] = _sha256(data)
    _write_json(_record_path(directory, i), record)
    write_bytes(pq, data)  # last: a part file on disk means the chunk is whole

def _check_part(plan: StudyPlan, directory: Path, i: int, pd):
    """(table, traces, None) of a finished part that is whole, or (None, None, why) of a
    damaged one, or (None, None, None) of a part not written yet."""
    pq, nc = _part_paths(directory, i)
    rec_path = _record_path(directory, i)
    if not pq.is_file():  # not written yet (or killed before its last write): to be run
        return None, None, None
    try:
        record = json.loads(rec_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None, None, "no record of how it was written"
    except (OSError, ValueError) as exc:
        return None, None, f"its record is unreadable ({exc})"
    start, variants = plan.chunk_block(i)
    data = pq.read_bytes()
    try:
        df = pd.read_parquet(pq)
    except Exception as exc:  # pyarrow raises several kinds on a bad file
        return None, None, f"unreadable, truncated? ({type(exc).__name__})"
    if len(df) != len(variants):
        return None, None, f"{len(df)} rows, the plan's chunk has {len(variants)}"
    if _schema(df) != record.get("columns"):
        got = dict(map(tuple, _schema(df)))
        want = dict(map(tuple, record.get("columns") or []))
        diff = sorted(set(got.items()) ^ set(want.items()))
        return None, None, f"another schema ({', '.join(f'{c}: {t}' for c, t in diff[:3])})"
    runs = df["run"].tolist() if "run" in df else []
    if runs != list(range(start, start + len(variants))):
        return None, None, f"rows of other runs than the plan's {start}…{start + len(variants) - 1}"
    labels = getattr(variants, "labels", None)
    if "label" in df and df["label"].tolist() != (
            labels() if labels is not None else [v.label for v in variants]):
        return None, None, "rows of other variants than the plan's (labels differ)"
    if _sha256(data) != record.get("sha256"):
        return None, None, "its content differs from what was written (SHA-256)"
    tr = None
    if plan.traces and not bool((df["status"] == "invalid").all()):
        if not nc.is_file():
            return None, None, "its traces file is missing"
        if _sha256(nc.read_bytes()) != record.get("traces_sha256"):
            return None, None, "its traces file differs from what was written (SHA-256)"
        tr = _read_netcdf(nc)
    return df, tr, None

def _connect(scheduler, workers: int | None):
    """(client, cleanup) for a scheduler address, ``"local"`` or a distributed.Client."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ParameterError(
            f"scheduler = {scheduler!r} needs Dask: pip install 'flexarm[dask]' "
            "(dask[distributed])") from None
    if isinstance(scheduler, Client):
        check_workers(scheduler)
        return scheduler, lambda: None
    if scheduler == "local":
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster, set_as_default=False)

        def cleanup():
            client.close()
            cluster.close()
        try:
            check_workers(client)
        except BaseException:
            cleanup()
            raise
        return client, cleanup
    if not isinstance(scheduler, str) or not scheduler:
        raise ParameterError(f"scheduler = {scheduler!r}: give a Dask scheduler address "
                             "(tcp://host:8786), 'local', or a distributed.Client")
    failure = None
    try:
        # not set as dask's default: a client sets dask.config's scheduler before it
        # connects and, when the connection fails, never restores it, so the next dask
        # computation in the process (xarray's NetCDF writer) would go to that address;
        # the chunks are submitted to this client explicitly anyway
        client = Client(scheduler, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        failure = str(exc)
    if failure is not None:
        # the half-made client lived on in the exception's frames until the interpreter
        # exited, where its __del__ waited 40 s for an event loop already stopped and
        # printed a TimeoutError: collected now, it closes while its loop still runs
        gc.collect()
        raise ParameterError(f"scheduler = {scheduler!r}: cannot connect to a Dask scheduler "
                             f"there ({failure}); give tcp://host:port or 'local'")
    try:
        check_workers(client)
    except BaseException:
        client.close()
        raise
    return client, client.close

#: how long a study waits for a cluster that has no worker yet (s)
WORKER_WAIT = 60.0

def check_workers(client) -> None:
    """ParameterError unless the cluster has a worker, and every worker runs the flexarm
    the client runs: the same version (distributed's own version report,
    :meth:`distributed.Client.get_versions`) and the same sources (the hash naming the
    compiled cache, :func:`flexarm._jit.source_hash`; an edited checkout keeps its version
    number). A study never mixes rows of two codes, and a worker without flexarm is named
    here, not in a pickling traceback of the first chunk."""
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT)
    except (TimeoutError, OSError) as exc:
        raise ParameterError(f"the Dask cluster at {client.scheduler.address} has no worker "
                             f"after {WORKER_WAIT:g} s ({type(exc).__name__}): start "
                             "workers ('dask worker ADDRESS') or use --scheduler local") from None
    versions = client.get_versions(packages=["flexarm"])["workers"]
    mine = __version__
    for address, info in sorted(versions.items()):
        theirs = ((info or {}).get("packages") or {}).get("flexarm")
        if theirs is None:
            raise ParameterError(f"Dask worker {address} has no flexarm installed (this client "
                                 f"runs flexarm {mine}): install the same flexarm on every "
                                 "worker")
        if theirs != mine:
            raise ParameterError(f"Dask worker {address} runs flexarm {theirs}, this client "
                                 f"flexarm {mine}: install the same flexarm on every worker")
    try:
        hashes = client.run(_code_hash)
    except Exception as exc:  # the worker cannot import flexarm, or its import fails
        raise ParameterError(f"a Dask worker cannot run flexarm {mine} "
                             f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]}): "
                             "install the same flexarm on every worker") from None
    for address, theirs in sorted(hashes.items()):
        if theirs != _code_hash():
            raise ParameterError(f"Dask worker {address} runs flexarm {mine} from other "
                                 f"sources (source hash {theirs}, this client's "
                                 f"{_code_hash()}): install the same flexarm on every worker")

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

    if workers is not None and not (isinstance(workers, int) and 1 <= workers <= MAX_WORKERS):
        raise ParameterError(f"workers = {workers!r}: valid range 1 ≤ workers ≤ {MAX_WORKERS}"
                             " (numba threads, at most the cores, or LocalCluster processes)")
    directory = Path(directory) if directory is not None else None
    key = plan.key()
    # connect first: a bad scheduler is bad input, and leaves no files behind
    client, cleanup = _connect(scheduler, workers) if scheduler is not None else (None, None)
    try:
        if directory is None:
            return _run(plan, key, directory, workers, client, progress, pd)

        with study_lock(directory):  # one process per study directory
            return _run(plan, key, directory, workers, client, progress, pd)
    finally:
        if cleanup is not None:
            cleanup()

def plan_kernel(plan: StudyPlan) -> str:
    """The batch kernel of every chunk of ``plan``, chosen once for the whole study
    (:func:`flexarm.sim.batch.choose_kernel`: a chunk alone is too small to repay the
    lockstep kernel's compilation, the study may be large enough)."""
    from ..sim.batch import choose_kernel  # deferred: numba

    b = plan.base
    try:
        return choose_kernel(len(plan.variants), b.sim.duration, b.plant, b.controller)
    except Exception:  # pragma: no cover - a base the batch cannot run: its rows say so
        return "auto"

def _run(plan: StudyPlan, key: str, directory: Path | None, workers, client, progress, pd):
    kernel = plan_kernel(plan)
    parts: dict[int, Any] = {}
    traces: dict[int, Any] = {}
    damaged: list[str] = []
    if directory is not None:
        _open_directory(plan, directory, key)
        for i in range(plan.n_chunks):
            df, tr, why = _check_part(plan, directory, i, pd)
            if df is not None:
                parts[i] = df
                if tr is not None:
                    traces[i] = tr
            elif why is not None:
                damaged.append(f"{_part_paths(directory, i)[0].name} ({why})")
        if damaged:
            print(f"flexarm: {directory}: recomputing {len(damaged)} damaged part"
                  f"{'s' if len(damaged) > 1 else ''}: {'; '.join(damaged)}", file=sys.stderr)
    resumed = len(parts)
    todo = [i for i in range(plan.n_chunks) if i not in parts]
    done_runs = sum(len(p) for p in parts.values())
    bar = _Progress(len(plan.variants), done_runs, progress, f"{plan.kind} {plan.name}")

    def finish(i, df, tr):
        nonlocal done_runs
        if directory is not None:
            _write_part(directory, i, plan.chunk_start(i), df, tr)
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
                start, vs = plan.chunk_block(i)
                fut = client.submit(run_chunk, base, vs, start, parallel=False,
                                    traces=plan.traces, kernel=kernel,
                                    key=f"flexarm-{key}-chunk-{i}", pure=False)
                futures[fut] = i
            # this client's own loop: as_completed would otherwise look up dask's default
            # client, and flexarm never makes one (no dask state of the process is touched)
            for fut in as_completed(list(futures), loop=client.loop):
                df, tr = fut.result()
                finish(futures[fut], df, tr)
        elif todo:
            _pipeline(plan, todo, workers, kernel, finish)
    finally:
        bar.close()

    table = pd.concat([parts[i] for i in range(plan.n_chunks)], ignore_index=True)
    table = table.sort_values("run", ignore_index=True)
    if table["run"].tolist() != list(range(len(plan.variants))):  # never a corrupt table
        raise RuntimeError(f"study {plan.name!r}: the parts do not make the plan's "
                           f"{len(plan.variants)} runs; nothing written")
    ds = None
    if plan.traces and traces:
        import xarray as xr

        ds = xr.concat([traces[i] for i in sorted(traces)], dim="run")
    if directory is not None:
        _write_parquet(directory / TABLE, table)
    result = StudyResult(plan=plan, table=table, traces=ds, directory=directory,
                         resumed_chunks=resumed, computed_chunks=len(todo),
                         damaged_parts=tuple(damaged))
    if directory is not None:
        _write_json(directory / SUMMARY, result.summary())
    return result

def _pipeline(plan: StudyPlan, todo: list[int], workers, kernel: str, finish) -> None:
    """The chunks ``todo`` in process, the compiled batch of one beside the Python of its
    neighbours: while chunk k runs (the batch kernels release the GIL), a helper thread
    makes chunk k−1's rows and part file (``finish``) and prepares chunk k+1. Each stage is
    :func:`~flexarm.studies.chunk.run_chunk`'s, so the rows are the same bit for bit; a
    chunk is written as soon as its rows are made, and an interrupted study waits for the
    part in hand before it stops (it loses at most the chunk in the kernel)."""

    def prepare(i):
        start, vs = plan.chunk_block(i)
        return prepare_chunk(plan.base, vs, start)

    def rows(i, work, results):
        tr = chunk_traces(work.scenarios, work.start) if plan.traces else None
        finish(i, chunk_table(work, results), tr)

    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="flexarm-chunk")
    written = None
    try:
        ahead = pool.submit(prepare, todo[0])
        for k, i in enumerate(todo):
            work = ahead.result()
            if k + 1 < len(todo):
                ahead = pool.submit(prepare, todo[k + 1])
            results = run_kernels(work, parallel=True, threads=workers, kernel=kernel)
            if written is not None:
                written.result()  # the previous part is on disk (or its error raised)
            written = pool.submit(rows, i, work, results)
        written.result()
    except BaseException:
        # interrupted: the finished chunk's part still reaches disk (it was queued before
        # the next chunk's preparation, which is dropped), then the interruption goes on
        if written is not None and not written.done():
            with contextlib.suppress(Exception):
                written.result()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _read_netcdf(path: Path):
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
