"""A study's summary: per-metric statistics, status counts, verdict fractions, the worst
runs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..analysis.verdict import summary_fractions
from ..errors import ParameterError
from ..sim.status import Status

#: a run's outcomes (:class:`flexarm.sim.status.Status`), in the order they are counted
STATUSES = tuple(s.value for s in Status)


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
