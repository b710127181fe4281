"""One chunk of a study: its variants through one compiled batch, as a table of rows
(metrics, status, verdicts, the variant's keys) and, optionally, traces."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis.verdict import VERDICT_COLUMNS, verdict_from_metrics, verdict_passes
from ..errors import ParameterError
from ..sim.cost import check_log_memory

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
    settings, as kernel arrays (:func:`flexarm.sim.batch.prepare_batch`). Variants that set
    the same plant numbers are perturbed together (:meth:`Perturber.plant_rows
    <flexarm.io.perturber.Perturber.plant_rows>`, their plant vectors made from the base's);
    any other, and every invalid one, through :class:`~flexarm.io.perturber.Perturber`."""
    from ..io.perturber import Perturber  # deferred: numba
    from ..plant.model import plant_vector  # deferred: numba
    from ..sim.batch import prepare_batch  # deferred: numba
    from ..sim.engine import substep_counts  # deferred: numba

    n = len(variants)
    scenarios: list = [None] * n
    vectors: list = [None] * n
    messages: list[str] = [""] * n
    perturb = Perturber(base)  # flexarm.io.perturber.perturb, fast for plant numbers
    for rows, fields, values in _plant_number_rows(variants):
        made, P = perturb.plant_rows(fields, values)
        for j, i in enumerate(rows):
            scenarios[i] = made[j]
            if P is not None and made[j] is not None:
                vectors[i] = P[j]
    for i in range(n):
        if scenarios[i] is not None:
            continue
        v = variants[i]  # of a block of samples: made here, for the rows left
        try:
            # the true plant is perturbed, the controller keeps its model (flexarm.io.design)
            scenarios[i] = perturb(v.overrides) if v.overrides else base
        except ParameterError as exc:
            messages[i] = " ".join(str(exc).split())
    work = ChunkWork(variants=variants, start=start, scenarios=scenarios, messages=messages)
    groups: dict[str, list[int]] = {}
    settings_key = _SettingsKeys()
    for i, s in enumerate(scenarios):
        if s is not None:
            groups.setdefault(settings_key(s), []).append(i)
    for idx in groups.values():
        first = scenarios[idx[0]]
        P = np.stack([vectors[i] if vectors[i] is not None else plant_vector(scenarios[i].plant)
                      for i in idx])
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


def _plant_number_rows(variants):
    """(rows, fields, values) of the variants that set only plant numbers
    (:func:`~flexarm.io.perturber.plant_fields`), grouped by the fields they set: a block
    of Monte Carlo samples gives its draws as they are; other variants' overrides are read
    as :class:`~flexarm.io.perturber.Perturber` reads them."""
    from ..io.perturber import Perturber, plant_fields  # deferred: numba

    numbers = getattr(variants, "plant_numbers", None)
    if numbers is not None:  # a block of samples made as columns
        keys, values = numbers()
        fields = plant_fields(keys)
        if fields is not None:
            yield list(range(len(variants))), fields, values
        return
    groups: dict[tuple, tuple[list[int], list[list[float]]]] = {}
    for i, v in enumerate(variants):
        updates = Perturber._plant_numbers(v.overrides) if v.overrides else None
        if not updates:
            continue
        fields = tuple((section, name) for section, f in updates.items() for name in f)
        rows, values = groups.setdefault(fields, ([], []))
        rows.append(i)
        values.append([f[name] for f in updates.values() for name in f])
    for fields, (rows, values) in groups.items():
        yield rows, fields, np.array(values, dtype=np.float64)


def run_kernels(work: ChunkWork, *, parallel: bool = True, threads: int | None = None,
                kernel: str = "auto") -> list:
    """The compiled half of a chunk: one :class:`~flexarm.sim.batch.BatchResult` per group
    of runs that share their settings."""
    from ..sim.batch import choose_kernel, run_prepared  # deferred: numba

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
    from ..sim.batch import METRIC_NAMES  # deferred: numba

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
    the metrics, status, failure time, message and verdicts, in one frame built once from
    whole columns of the study table's types (:func:`head_columns`)."""
    import pandas as pd

    cols = head_columns(variants, start)
    for k, a in metrics.items():
        cols[k] = np.asarray(a, dtype=np.float64)
    cols["status"] = _text(np.asarray(status).astype(str).tolist(), pd)
    cols["failure_time_s"] = np.asarray(failure, dtype=np.float64)
    cols["message"] = _text(messages, pd)
    cols.update(_verdict_columns(scenarios, metrics, status))
    return pd.DataFrame(cols)


def head_columns(variants, start: int) -> dict:
    """The variants' own columns of a study table — run, label, parameters (key path →
    value), seed and sample (−1: not a Monte Carlo sample) — as whole columns. Variants
    with the same parameters, each of one type in every row (floats, integers, booleans or
    strings), give one array per column; others (a parameter some rows lack, mixed types)
    are typed as a frame of their rows types them, then :func:`_columns`."""
    import pandas as pd

    block = getattr(variants, "head_columns", None)  # samples made as columns already
    cols = block(start) if block is not None else None
    if cols is not None:
        return cols
    n = len(variants)
    keys = list(variants[0].params) if n else []
    uniform = all(list(v.params) == keys for v in variants)
    params = {k: _param_column([v.params[k] for v in variants], pd) for k in keys} \
        if uniform else {}
    ids = [-1 if x is None else int(x) for v in variants for x in (v.seed, v.sample)]
    if not uniform or any(c is None for c in params.values()) \
            or not all(-2**63 <= x < 2**63 for x in ids):
        rows = []
        for i, v in enumerate(variants):
            row = {"run": start + i, "label": v.label}
            row.update(v.params)
            row["seed"] = -1 if v.seed is None else int(v.seed)
            row["sample"] = -1 if v.sample is None else int(v.sample)
            rows.append(row)
        head = _columns(pd.DataFrame(rows))
        return {c: head[c] for c in head.columns}
    return {"run": np.arange(start, start + n, dtype=np.int64),
            "label": _text([v.label for v in variants], pd),
            **params,
            "seed": np.array(ids[0::2], dtype=np.int64),
            "sample": np.array(ids[1::2], dtype=np.int64)}


def _param_column(values: list, pd):
    """One parameter's values as a column of their one type, or None (mixed, missing)."""
    kinds = {type(v) for v in values}
    if kinds == {float}:
        return np.array(values, dtype=np.float64)
    if kinds == {bool}:
        return np.array(values, dtype=bool)
    if kinds == {int} and all(-2**63 <= v < 2**63 for v in values):
        return np.array(values, dtype=np.int64)
    if kinds == {str}:
        return _text(values, pd)
    return None


def _text(values, pd):
    """A column of strings, of the type pandas gives a list of them (``str`` from pandas 3,
    ``object`` before): the type a frame of the rows had."""
    return pd.Series(list(values)).array


def _verdict_columns(scenarios, metrics, status) -> dict:
    """The task verdicts of each row (:mod:`flexarm.analysis.verdict`; the force at t_f:
    the kernel keeps no traces), one boolean column each, and the failures as text. The
    rows of one controller and duration are judged together
    (:func:`~flexarm.analysis.verdict.verdict_passes`); a row that fails a verdict is
    judged alone for the text of its failures."""
    import pandas as pd

    n = len(scenarios)
    out = {c: np.zeros(n, dtype=bool) for c in VERDICT_COLUMNS}
    failures = np.full(n, "invalid", dtype=object)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, s in enumerate(scenarios):
        if s is not None:
            groups.setdefault((id(s.controller), id(s.sim)), []).append(i)
    for rows in groups.values():
        idx = np.array(rows)
        ok = verdict_passes({k: a[idx] for k, a in metrics.items()}, status[idx],
                            scenarios[rows[0]])
        for c in VERDICT_COLUMNS:
            out[c][idx[ok]] = True
        failures[idx[ok]] = ""
        for i in idx[~ok]:
            v = verdict_from_metrics({**{k: a[i] for k, a in metrics.items()},
                                      "status": str(status[i])}, scenarios[i])
            for c, passed in v.columns().items():
                out[c][i] = bool(passed)
            failures[i] = "; ".join(v.failures)
    out["verdict_failures"] = _text(failures.tolist(), pd)
    return out

def chunk_traces(scenarios, start: int):
    """Full traces of the valid runs of a chunk (single runs of the compiled kernel)."""
    import xarray as xr

    from ..io.scenario import run_scenario  # deferred: numba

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
    from ..sim._kernel import SIGNALS  # deferred: numba

    units = {n: u for n, u, _ in SIGNALS}
    units.update({"theta_d": "rad", "sigma": "rad/s", "lambda_hat": "1"})
    ds = xr.Dataset(
        {name: (("run", "time"), np.stack(cols), {"units": units.get(name, "")})
         for name, cols in data.items()},
        coords={"run": ("run", np.array(runs, dtype=np.int64)),
                "time": ("time", time_axis, {"units": "s"})})
    return ds
