"""Figures of a controller comparison (:mod:`flexarm.evaluation.compare`).

* :func:`responses` — the Fig. 14 style: the scenario as given, one colour per controller,
  panels (a) θd and θt [deg], (b) F_e with F_d [N], (c) Γ_l [N·m], (d) applied u [V];
* :func:`mc_boxplots` — one box per controller for each Monte Carlo metric (runs that
  completed).

Plain :class:`matplotlib.figure.Figure` objects (no pyplot), saved with
:func:`flexarm.figures.runs.save_figures`.
"""

from __future__ import annotations

import numpy as np

from ..params import DEG_PER_RAD

__all__ = ["MC_PANELS", "mc_boxplots", "responses"]

_PANELS = (("tip_angle", DEG_PER_RAD, "θt [deg]", "(a) tip angle; dashed: θd"),
           ("contact_force", 1.0, "F_e [N]", "(b) contact force; dashed: F_d"),
           ("coupling_torque", 1.0, "Γ_l [N·m]", "(c) coupling torque"),
           ("applied_voltage", 1.0, "u [V]", "(d) applied voltage"))
#: Monte Carlo metric → axis label
MC_PANELS = {"e_p_deg": "e_p [deg]", "e_f_N": "e_f [N]", "rmsv_V": "RMSV [V]",
             "u_max_V": "max |u| [V]"}


def _colors(n: int):
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def responses(comparison):
    """Overlaid responses of every controller on the scenario as given (Fig. 14 style)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 8.2), layout="constrained")
    axes = fig.subplots(len(_PANELS), 1, sharex=True)
    runs = comparison.runs
    for (name, cr), color in zip(runs.items(), _colors(len(runs)), strict=True):
        r = cr.result
        t = np.asarray(r.t)
        for ax, (sig, scale, _, _) in zip(axes, _PANELS, strict=True):
            ax.plot(t, np.asarray(r[sig]) * scale, color=color, lw=1.1, label=name)
    first = next(iter(runs.values()), None)
    if first is not None and "theta_d" in first.result.internals:
        axes[0].plot(first.result.t, np.asarray(first.result["theta_d"]) * DEG_PER_RAD,
                     "k--", lw=0.8, label="θd")
    F_d = float(comparison.scenario.controller.desired_force)
    axes[1].axhline(F_d, color="k", ls="--", lw=0.8)
    for ax, (_, _, ylabel, title) in zip(axes, _PANELS, strict=True):
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].legend(fontsize=8, ncol=3)
    fig.suptitle(f"{comparison.scenario.name}: controllers compared", fontsize=10)
    return fig


def mc_boxplots(comparison):
    """Box plots of the Monte Carlo metrics, one box per controller (completed runs)."""
    from matplotlib.figure import Figure

    runs = {n: cr for n, cr in comparison.runs.items() if cr.mc is not None}
    if not runs:
        raise ValueError("mc_boxplots: the comparison has no Monte Carlo runs (mc = 0)")
    fig = Figure(figsize=(9.0, 6.5), layout="constrained")
    axes = np.ravel(fig.subplots(2, 2))
    names = list(runs)
    for ax, (key, label) in zip(axes, MC_PANELS.items(), strict=True):
        data = []
        for n in names:
            mc = runs[n].mc
            v = np.asarray(mc["metrics"][key], float)[mc["status"] == "completed"]
            data.append(v[np.isfinite(v)])
        ax.boxplot(data, tick_labels=names)
        ax.set_ylabel(label)
        ax.tick_params(axis="x", labelrotation=30, labelsize=8)
        ax.grid(alpha=0.3, axis="y")
    n = next(iter(runs.values())).mc["n"]
    fig.suptitle(f"{comparison.scenario.name}: Monte Carlo over the true plant, {n} plants",
                 fontsize=10)
    return fig
