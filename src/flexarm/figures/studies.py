"""Figures of a study's table: a sweep's metric over its keys, a Monte Carlo's distributions.

=============  ==============================================================================
sweep (grid)   two keys: a heatmap of the metric (one cell per run, value written in it);
               one key: the metric against the key; more keys: the heatmap of the first
               two, each cell the mean over the others (said in the title)
sweep (oat)    one panel per key: the metric against that key, the others at the base value
mc             per metric: a histogram and the empirical CDF (ECDF) of the completed runs
=============  ==============================================================================

Runs whose task failed (``verdict_passed`` false) or that did not complete (``status``)
are marked in every figure: a red-edged cell with ✗ in a heatmap, a red ✗ on a line, a
separate red histogram and red ticks under the ECDF; runs without a value (diverged,
failed, invalid) are counted in the title. Every figure carries its base scenario
(:func:`flexarm.figures.runs.stamp`). Figures are :class:`matplotlib.figure.Figure` objects made
without pyplot, as in :mod:`flexarm.figures.runs`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ParameterError

__all__ = ["DEFAULT_METRICS", "failed_runs", "mc_figure", "metric_columns", "sweep_figure"]

#: metrics drawn when none is named
DEFAULT_METRICS = ("e_p_deg", "e_f_N", "rmsv_V", "force_error_final_pct")

#: columns of a study table that are not metrics (identity of a run)
_NOT_METRICS = ("run", "seed", "sample", "failure_time_s", "nominal_run")

FAILED_COLOR = "tab:red"


def failed_runs(table) -> set[int]:
    """Runs whose task failed or that did not complete (the study table's verdict/status)."""
    bad = table["status"].astype(str) != "completed"
    if "verdict_passed" in table:
        bad |= ~table["verdict_passed"].astype(bool)
    return {int(r) for r in table.loc[bad, "run"]}


def metric_columns(table) -> list[str]:
    """The numeric metric columns of a study table (not its parameters, ids or verdicts)."""
    import pandas as pd

    return [str(name) for name in table.columns
            if name not in _NOT_METRICS and "." not in name and ":" not in name
            and pd.api.types.is_numeric_dtype(table[name])
            and not pd.api.types.is_bool_dtype(table[name])]


def check_metrics(table, metrics: Sequence[str] | None) -> list[str]:
    """``metrics`` checked against the table (default :data:`DEFAULT_METRICS` present)."""
    valid = metric_columns(table)
    if not metrics:
        return [m for m in DEFAULT_METRICS if m in valid] or valid[:1]
    for m in metrics:
        if m not in valid:
            raise ParameterError(f"--metric {m!r}: not a metric of this study; valid metrics "
                                 f"are {', '.join(valid)}")
    return list(dict.fromkeys(metrics))


def _new(nrows: int, ncols: int, width: float, height: float):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def _ticks(values) -> tuple[list, list[str]]:
    """Sorted distinct values of an axis and their tick labels."""
    distinct = sorted(set(values.tolist()), key=lambda v: (isinstance(v, str), v))
    return distinct, [f"{v:.4g}" if isinstance(v, float) else str(v) for v in distinct]


def _missing(table, metric) -> str:
    n = int(table[metric].isna().sum())
    return f"; {n} run(s) without a value" if n else ""


def _line(ax, table, key, metric, failed) -> None:
    order = table.sort_values(key)
    x, y = order[key].to_numpy(), order[metric].to_numpy(dtype=float)
    numeric = np.issubdtype(x.dtype, np.number) and x.dtype != bool
    xs = x.astype(float) if numeric else np.arange(len(x))
    ax.plot(xs, y, "o-", color="black", lw=1.0, ms=4, label=metric)
    bad = order["run"].isin(list(failed)).to_numpy()
    if bad.any():
        ax.plot(xs[bad], y[bad], "x", color=FAILED_COLOR, ms=9, mew=2, ls="none",
                label="task failed / not completed")
    if not numeric:
        ax.set_xticks(xs, [str(v) for v in x])
    ax.set_xlabel(key)
    ax.set_ylabel(metric)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)


def _heatmap(fig, ax, table, keys, metric, failed) -> None:
    ykey, xkey = keys[0], keys[1]
    yv, ylab = _ticks(table[ykey])
    xv, xlab = _ticks(table[xkey])
    grid = np.full((len(yv), len(xv)), np.nan)
    bad = np.zeros_like(grid, dtype=bool)
    for i, a in enumerate(yv):
        for j, b in enumerate(xv):
            cell = table[(table[ykey] == a) & (table[xkey] == b)]
            if len(cell):
                grid[i, j] = float(np.nanmean(cell[metric].to_numpy(dtype=float))) \
                    if cell[metric].notna().any() else np.nan
                bad[i, j] = bool(cell["run"].isin(list(failed)).any())
    from matplotlib import colormaps
    from matplotlib.patches import Rectangle

    cmap = colormaps["viridis"].with_extremes(bad="0.85")
    im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap)
    fig.colorbar(im, ax=ax, label=metric)
    ax.set_xticks(range(len(xv)), xlab)
    ax.set_yticks(range(len(yv)), ylab)
    ax.set_xlabel(xkey)
    ax.set_ylabel(ykey)
    finite = grid[np.isfinite(grid)]
    mid = 0.5 * (finite.min() + finite.max()) if finite.size else 0.0
    for i in range(len(yv)):
        for j in range(len(xv)):
            v = grid[i, j]
            text = "no value" if not np.isfinite(v) else f"{v:.3g}"
            if bad[i, j]:
                text += " ✗"
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False,
                                       edgecolor=FAILED_COLOR, lw=2.0))
            ax.text(j, i, text, ha="center", va="center", fontsize=8,
                    color="white" if np.isfinite(v) and v < mid else "black")


def sweep_figure(table, keys: Sequence[str], metric: str, *, mode: str = "grid",
                 base=None, title: str = ""):
    """The metric of a sweep over its keys (see the module's table); ``base``: the base
    scenario, for the stamp (and the base values of a one-at-a-time sweep)."""
    from .runs import stamp  # deferred: pydantic

    failed = failed_runs(table)
    keys = list(keys)
    note = f" ({len(failed)} of {len(table)} runs: task failed or not completed, marked ✗)" \
        if failed else ""
    if mode == "oat":
        fig, axes = _new(len(keys), 1, 7.5, 0.8 + 2.6 * len(keys))
        base_row = table.iloc[0]  # the base run comes first
        for ax, key in zip(axes[:, 0], keys, strict=True):
            others = [k for k in keys if k != key]
            rows = table[np.logical_and.reduce([table[k] == base_row[k] for k in others])] \
                if others else table
            _line(ax, rows, key, metric, failed)
    elif len(keys) == 1:
        fig, axes = _new(1, 1, 7.5, 3.6)
        _line(axes[0, 0], table, keys[0], metric, failed)
    else:
        fig, axes = _new(1, 1, 7.5, 4.8)
        _heatmap(fig, axes[0, 0], table, keys, metric, failed)
        if len(keys) > 2:
            note += f"; each cell the mean over {', '.join(keys[2:])}"
    fig.suptitle((title or f"{metric} over {' × '.join(keys)}") + _missing(table, metric),
                 fontsize=10)
    axes[0, 0].set_title(note.lstrip("; ").strip(), fontsize=8, loc="left")
    return stamp(fig, base, prefix="base scenario: ") if base is not None else fig


def mc_figure(table, metric: str, *, base=None, title: str = ""):
    """Histogram and empirical CDF of ``metric`` over the completed runs of a Monte Carlo;
    runs whose task failed in red (a histogram of their own, ticks under the ECDF)."""
    from .runs import stamp  # deferred: pydantic

    failed = failed_runs(table)
    values = table[metric].to_numpy(dtype=float)
    ok = np.isfinite(values)
    is_bad = table["run"].isin(list(failed)).to_numpy()
    fig, axes = _new(1, 2, 9.0, 3.6)
    hist, cdf = axes[0]
    finite = values[ok]
    bins = np.histogram_bin_edges(finite, bins="auto") if finite.size else 10
    good_v, bad_v = values[ok & ~is_bad], values[ok & is_bad]
    hist.hist([good_v, bad_v], bins=bins, stacked=True, color=["0.35", FAILED_COLOR],
              label=[f"task passed ({good_v.size})", f"task failed ({bad_v.size})"])
    hist.set_xlabel(metric)
    hist.set_ylabel("runs")
    hist.set_title("(a) histogram", loc="left", fontsize=10)
    xs = np.sort(finite)
    if xs.size:
        cdf.step(xs, np.arange(1, xs.size + 1) / xs.size, where="post", color="black",
                 label=f"ECDF ({xs.size} runs)")
    if bad_v.size:
        cdf.plot(bad_v, np.zeros_like(bad_v), "|", color=FAILED_COLOR, ms=12, mew=1.5,
                 label="task failed", clip_on=False)
    cdf.set_ylim(-0.02, 1.02)
    cdf.set_xlabel(metric)
    cdf.set_ylabel("fraction of runs ≤ x")
    cdf.set_title("(b) empirical CDF", loc="left", fontsize=10)
    # one legend for both panels, below them on the left (the stamp takes the right corner)
    handles = [h for ax in (hist, cdf) for h in ax.get_legend_handles_labels()[0]]
    labels = [lab for ax in (hist, cdf) for lab in ax.get_legend_handles_labels()[1]]
    fig.legend(handles, labels, loc="outside lower left", ncols=2, fontsize=8)
    for ax in (hist, cdf):
        ax.grid(True, alpha=0.3)
    fig.suptitle((title or f"{metric}: {len(table)} Monte Carlo runs") + _missing(table, metric),
                 fontsize=10)
    return stamp(fig, base, prefix="base scenario: ") if base is not None else fig
