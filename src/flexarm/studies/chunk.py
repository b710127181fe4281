"""One chunk of a study: its variants through one compiled batch, as a table of rows
(metrics, status, verdicts, the variant's keys) and, optionally, traces."""

from __future__ import annotations

import json
from collections.abc import Sequence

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

def run_chunk(base, variants: Sequence[Variant], start: int, *, parallel: bool = True,
              threads: int | None = None, traces: bool = False, kernel: str = "auto"):
    """Run variants ``start, start+1, …`` of a study; returns (DataFrame, traces or None).

    This is the unit of work of a study (a Dask task): self-contained, deterministic,
    its rows independent of how the study was cut into chunks. ``kernel``: the batch kernel
    (:func:`flexarm.sim.batch.simulate_batch`'s; the study picks one for all its chunks).
    """
    import pandas as pd

    from ..io.perturber import Perturber
    from ..sim.batch import METRIC_NAMES, simulate_batch

    scenarios: list = []
    messages: list[str] = []
    perturb = Perturber(base)  # flexarm.io.design.perturb, fast for plant numbers
    for v in variants:
        try:
            # the true plant is perturbed, the controller keeps its model (flexarm.io.design)
            s = perturb(v.overrides) if v.overrides else base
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
                               initials=[scenarios[i].initial for i in idx],
                               sensors=[scenarios[i].sensors for i in idx],
                               metric_windows=(first.metrics.t_c, first.metrics.t_p),
                               parallel=parallel, threads=threads, kernel=kernel)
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
