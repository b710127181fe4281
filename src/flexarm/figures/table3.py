"""Figures of the report that are not paper figures (the paper's Table III beside ours)."""

from __future__ import annotations

import numpy as np

from ..analysis.metrics import TABLE_III

_COLUMNS = (("e_p_deg", "e_p [deg]"), ("e_f_N", "e_f [N]"), ("rmsv_V", "RMSV [V]"))


def table3_figure(runs: dict):
    """Grouped bars: the paper's Table III numbers and ours at λ = 0.8 and 0.7, per controller.

    ``runs[(λ, "with_do"|"without_do")] = (scenario, result, metrics)``.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 3.2), layout="constrained")
    axes = fig.subplots(1, len(_COLUMNS))
    groups = (("with_do", "with DO"), ("without_do", "without DO"))
    series = (("paper", "paper (Table III)", "0.55"),
              (0.8, "ours, λ = 0.8", "black"), (0.7, "ours, λ = 0.7", "tab:green"))
    x = np.arange(len(groups))
    width = 0.26
    for ax, (column, label) in zip(axes, _COLUMNS, strict=True):
        for i, (which, name, color) in enumerate(series):
            values = [TABLE_III[g][column] if which == "paper"
                      else runs[(which, g)][2].to_dict()[column] for g, _ in groups]
            ax.bar(x + (i - 1) * width, values, width, color=color, label=name)
        ax.set_xticks(x, [g for _, g in groups])
        ax.set_title(label, fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper left")
    return fig
