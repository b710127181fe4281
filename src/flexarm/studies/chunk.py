"""One chunk of a study: its variants through one compiled batch, as a table of rows
(metrics, status, verdicts, the variant's keys) and, optionally, traces."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError

from .plan import (
    TRACE_INTERNALS,
    TRACE_SIGNALS,
    Variant,
)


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

class _SettingsKeys:
    """:func:`_settings_key` of a chunk's scenarios, computed once per distinct settings
    objects (a study's variants share their base's sampling and windows objects)."""

    def __init__(self):
        self._memo: dict[tuple, str] = {}

    def __call__(self, s) -> str:
        beam = s.plant.beam if s.plant.link_model == "beam" else None
        ident = (id(s.sim), id(s.metrics), s.plant.link_model, id(beam))
        key = self._memo.get(ident)
        if key is None:
            key = self._memo[ident] = _settings_key(s)
        return key


@dataclass
class ChunkWork:
    """A chunk between its stages: its variants as scenarios (None: invalid, with the
    message), and the kernel arrays of each group of runs that share their settings."""

    variants: Sequence[Variant]
    start: int
    scenarios: list
    messages: list[str]
    batches: list[tuple[list[int], Any]] = field(default_factory=list)  # (rows, PreparedBatch)


def run_chunk(base, variants: Sequence[Variant], start: int, *, parallel: bool = True,
              threads: int | None = None, traces: bool = False, kernel: str = "auto"):
    """Run variants ``start, start+1, …`` of a study; returns (DataFrame, traces or None).

    This is the unit of work of a study (a Dask task): self-contained, deterministic,
    its rows independent of how the study was cut into chunks. ``kernel``: the batch kernel
    (:func:`flexarm.sim.batch.simulate_batch`'s; the study picks one for all its chunks).
    Its stages, in order: :func:`prepare_chunk` (Python), :func:`run_kernels` (compiled),
    :func:`chunk_table` (Python).
    """
    work = prepare_chunk(base, variants, start)
    df = chunk_table(work, run_kernels(work, parallel=parallel, threads=threads,
                                       kernel=kernel))
    tr = chunk_traces(work.scenarios, start) if traces else None
    return df, tr


def prepare_chunk(base, variants: Sequence[Variant], start: int) -> ChunkWork:
    """The Python half of a chunk: each variant's scenario (perturbed, checked), grouped by
    settings, as kernel arrays (:func:`flexarm.sim.batch.prepare_batch`)."""
    from ..io.perturber import Perturber
    from ..plant.model import plant_vector
    from ..sim.batch import prepare_batch
    from ..sim.engine import substep_counts

    scenarios: list = []
    messages: list[str] = []
    perturb = Perturber(base)  # flexarm.io.perturber.perturb, fast for plant numbers
    for v in variants:
        try:
            # the true plant is perturbed, the controller keeps its model (flexarm.io.design)
            scenarios.append(perturb(v.overrides) if v.overrides else base)
            messages.append("")
        except ParameterError as exc:
            scenarios.append(None)
            messages.append(" ".join(str(exc).split()))
    work = ChunkWork(variants=variants, start=start, scenarios=scenarios, messages=messages)
    groups: dict[str, list[int]] = {}
    settings_key = _SettingsKeys()
    for i, s in enumerate(scenarios):
        if s is not None:
            groups.setdefault(settings_key(s), []).append(i)
    for idx in groups.values():
        first = scenarios[idx[0]]
        P = np.stack([plant_vector(scenarios[i].plant) for i in idx])
        # a model too stiff to integrate (sub-steps over the cap) is an invalid row
        counts, errors = substep_counts(P, first.sim)
        keep = [j for j, e in enumerate(errors) if not e]
        for j, e in enumerate(errors):
            if e:
                scenarios[idx[j]] = None
                messages[idx[j]] = " ".join(e.split())
        if not keep:
            continue
        idx = [idx[j] for j in keep]
        work.batches.append((idx, prepare_batch(
            [scenarios[i].plant for i in idx], [scenarios[i].controller for i in idx],
            first.sim, initials=[scenarios[i].initial for i in idx],
            sensors=[scenarios[i].sensors for i in idx],
            metric_windows=(first.metrics.t_c, first.metrics.t_p),
            vectors=P[keep], substeps=counts[keep])))
    return work


def run_kernels(work: ChunkWork, *, parallel: bool = True, threads: int | None = None,
                kernel: str = "auto") -> list:
    """The compiled half of a chunk: one :class:`~flexarm.sim.batch.BatchResult` per group
    of runs that share their settings."""
    from ..sim.batch import choose_kernel, run_prepared

    results = []
    for idx, prepared in work.batches:
        chosen = kernel
        if kernel == "auto":
            s = work.scenarios[idx[0]]
            chosen = choose_kernel(len(idx), s.sim.duration, s.plant, s.controller)
        results.append(run_prepared(prepared, parallel=parallel, threads=threads,
                                    kernel=chosen))
    return results


def chunk_table(work: ChunkWork, results: Sequence) -> Any:
    """The chunk's rows from its kernels' results (invalid rows with their messages)."""
    from ..sim.batch import METRIC_NAMES

    n = len(work.variants)
    metrics = {k: np.full(n, np.nan) for k in METRIC_NAMES}
    status = np.array(["invalid"] * n, dtype=object)
    failure = np.full(n, np.nan)
    for (idx, _), batch in zip(work.batches, results, strict=True):
        rows = np.array(idx)
        for k in METRIC_NAMES:
            metrics[k][rows] = batch.metrics[k]
        status[rows] = batch.status.astype(str)
        failure[rows] = batch.failure_time
    return _table(work.variants, work.start, metrics, status, failure, work.messages,
                  work.scenarios)


def _table(variants, start, metrics, status, failure, messages, scenarios):
    """The chunk's rows: the variants' columns (run, label, parameters, seed, sample), then
    the metrics, status, failure time, message and verdicts, in one frame."""
    import pandas as pd

    rows = []
    for i, v in enumerate(variants):
        row = {"run": start + i, "label": v.label}
        row.update(v.params)
        row["seed"] = -1 if v.seed is None else int(v.seed)
        row["sample"] = -1 if v.sample is None else int(v.sample)
        rows.append(row)
    head = pd.DataFrame(rows)
    cols = {c: head[c] for c in head.columns}
    for k, a in metrics.items():
        cols[k] = a.astype(float)
    cols["status"] = status.astype(str)
    cols["failure_time_s"] = failure
    cols["message"] = messages
    cols.update(_verdict_columns(scenarios, metrics, status))
    return _columns(pd.DataFrame(cols))


def _verdict_columns(scenarios, metrics, status) -> dict:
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
    out = {c: np.array(cols[c], dtype=bool) for c in VERDICT_COLUMNS}
    out["verdict_failures"] = failures
    return out

def chunk_traces(scenarios, start: int):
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
            n_time = s.sim.n_logged  # every sim.log_every-th sample, as the kernel logs
            time_axis = (np.arange(n_time) * s.sim.log_every) * s.sim.sample_time
        r = run_scenario(s)
        runs.append(start + i)
        for name in TRACE_SIGNALS + TRACE_INTERNALS:
            col = np.full(n_time, np.nan)
            values = np.asarray(r[name], dtype=float)[:n_time]
            col[: values.shape[0]] = values
            data.setdefault(name, []).append(col)
    if not runs:
        return None
    from ..sim._kernel import SIGNALS

    units = {n: u for n, u, _ in SIGNALS}
    units.update({"theta_d": "rad", "sigma": "rad/s", "lambda_hat": "1"})
    ds = xr.Dataset(
        {name: (("run", "time"), np.stack(cols), {"units": units.get(name, "")})
         for name, cols in data.items()},
        coords={"run": ("run", np.array(runs, dtype=np.int64)),
                "time": ("time", time_axis, {"units": "s"})})
    return ds
