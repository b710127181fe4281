"""What a tuning study leaves in its directory, each file written whole (flexarm._atomic).

``best.toml`` (the best feasible gains as a scenario that loads and validates),
``trials.parquet`` (one row per completed trial), ``tune.json`` (the summary of ``--json``),
``convergence.png`` (value per trial and best so far) and ``pareto.png`` (nominal against
robust value of the feasible trials, the non-dominated ones joined). Figures are
matplotlib ``Figure`` objects (no pyplot state).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .._atomic import atomic_write
from ..io.results import write_text

__all__ = ["best_scenario", "summary", "trials_table", "write_outputs"]


def _feasible(t) -> bool:
    return bool(t.user_attrs.get("feasible", False))


def _best(trials):
    ok = [t for t in trials if _feasible(t)]
    pool = ok or list(trials)
    return min(pool, key=lambda t: t.value) if pool else None


def _plain(v):
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return None if not math.isfinite(v) else v
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def summary(problem, trials) -> dict:
    """``best_value``, ``best_params`` (by scenario key), ``n_trials``, ``baseline_value``, …"""
    best = _best(trials)
    base = [t for t in trials if t.user_attrs.get("baseline")]
    return {
        "scenario": problem.base.name,
        "objective": problem.objective.text,
        "robust": problem.robust if problem.robust_runs else None,
        "n_runs_per_trial": len(problem.variants),
        "best_value": _plain(best.value) if best else None,
        "best_params": {k: _plain(v) for k, v in best.params.items()} if best else {},
        "best_feasible": _feasible(best) if best else False,
        "best_nominal_value": _plain(best.user_attrs.get("nominal_value")) if best else None,
        "best_trial": best.number if best else None,
        "n_trials": len(trials),
        "n_feasible": sum(map(_feasible, trials)),
        "baseline_value": _plain(base[0].value) if base else None,
        "baseline_feasible": _feasible(base[0]) if base else None,
        "baseline_nominal_value": (_plain(base[0].user_attrs.get("nominal_value"))
                                   if base else None),
        "baseline_params": {k: _plain(v) for k, v in problem.baseline.items()},
        "best_violations": list(best.user_attrs.get("violations") or []) if best else [],
        "best_robust_value": _plain(best.user_attrs.get("robust_value")) if best else None,
        "no_worse": list(getattr(problem, "no_worse", ())),
        **_times(trials),
    }


def _times(trials) -> dict:
    """``trials_wall_s`` (first start to last completion, resumed pauses included) and
    ``trials_compute_s`` (the trials' own durations, summed)."""
    start = [t.datetime_start for t in trials if t.datetime_start]
    end = [t.datetime_complete for t in trials if t.datetime_complete]
    dur = [t.duration.total_seconds() for t in trials if t.duration]
    return {"trials_wall_s": (max(end) - min(start)).total_seconds() if start and end else None,
            "trials_compute_s": float(sum(dur)) if dur else None}


def trials_table(problem, trials):
    import pandas as pd

    rows = []
    for t in sorted(trials, key=lambda t: t.number):
        row = {"trial": t.number, "value": t.value, "feasible": _feasible(t),
               "baseline": bool(t.user_attrs.get("baseline", False)),
               "nominal_value": t.user_attrs.get("nominal_value"),
               "robust_value": t.user_attrs.get("robust_value"),
               "violations": "; ".join(t.user_attrs.get("violations", [])),
               "duration_s": (t.duration.total_seconds() if t.duration else float("nan"))}
        for p in problem.params:
            row[p.key] = t.params.get(p.key)
        for k, v in (t.user_attrs.get("metrics") or {}).items():
            row[f"nominal.{k}"] = v
        rows.append(row)
    df = pd.DataFrame(rows)
    for c in ("value", "nominal_value", "robust_value"):
        if c in df:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype("float64")
    for p in problem.params:  # one type per column (Parquet)
        if p.kind == "categorical" and p.key in df:
            df[p.key] = df[p.key].map(str)
    return df


def best_scenario(problem, trials):
    from ..io.scenario import apply_overrides, format_value  # deferred: numba

    best = _best(trials)
    if best is None:
        return None
    return apply_overrides(problem.base, [f"{k}={format_value(v)}"
                                          for k, v in best.params.items()])


def convergence_figure(df):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    feas = df["feasible"].to_numpy(dtype=bool)
    v = df["value"].to_numpy(dtype=float)
    ax.plot(df["trial"][feas], v[feas], "o", ms=3, label="feasible trial")
    if (~feas).any():
        ax.plot(df["trial"][~feas], np.full((~feas).sum(), np.nan), "x")
    best = np.fmin.accumulate(np.where(feas, v, np.nan))
    ax.step(df["trial"], best, where="post", color="C3", label="best so far")
    if df["baseline"].any():
        b = df[df["baseline"]].iloc[0]
        if bool(b["feasible"]):
            ax.axhline(float(b["value"]), color="0.5", ls="--", label="scenario's own gains")
    if feas.any() and np.all(v[feas] > 0):
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective")
    ax.set_title(f"convergence ({int((~feas).sum())} infeasible trials not shown)")
    ax.legend(loc="upper right", fontsize="small")
    return fig


def pareto_figure(df):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.6, 4.6), layout="constrained")
    ax = fig.add_subplot()
    d = df[df["feasible"]]
    x, y = d["nominal_value"].to_numpy(float), d["robust_value"].to_numpy(float)
    ax.plot(x, y, "o", ms=3, alpha=0.6, label="feasible trials")
    if len(d):
        order = np.lexsort((y, x))
        front, best_y = [], np.inf
        for i in order:
            if y[i] < best_y:
                front.append(i)
                best_y = y[i]
        ax.plot(x[front], y[front], "-o", color="C3", ms=4, label="non-dominated")
        b = d[d["baseline"]]
        if len(b):
            ax.plot(b["nominal_value"], b["robust_value"], "k*", ms=12, label="scenario's gains")
    ax.set_xlabel("nominal objective")
    ax.set_ylabel("robust objective")
    ax.set_title("nominal against robust performance")
    ax.legend(fontsize="small")
    return fig


def write_outputs(problem, trials, directory) -> list[Path]:
    """Write best.toml, trials.parquet, tune.json and the two figures; returns the paths."""
    from ..io.scenario import scenario_to_toml  # deferred: numba
    from ..figures.runs import save_figures  # deferred: pydantic

    out = Path(directory)
    df = trials_table(problem, trials)
    written = []
    best = best_scenario(problem, trials)
    if best is not None:
        written.append(write_text(out / "best.toml", scenario_to_toml(best)))
    pq = out / "trials.parquet"
    atomic_write(pq, lambda tmp: df.to_parquet(tmp, index=False))
    written.append(pq)
    written.append(write_text(out / "tune.json",
                              json.dumps(summary(problem, trials), indent=2) + "\n"))
    figs = {"convergence": convergence_figure(df), "pareto": pareto_figure(df)}
    return written + save_figures(figs, out)
