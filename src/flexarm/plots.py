"""Figures of the paper (Figs. 7–9, 14–15) from simulation results.

Agg-safe by construction: figures are :class:`matplotlib.figure.Figure` objects made
without :mod:`matplotlib.pyplot`, so no GUI backend is touched, nothing global is
registered and nothing needs closing; :func:`save_figures` renders them to PNG.

Every function takes one result (or two for the comparisons) and, optionally, the
axes to draw into (``ax=`` or ``axes=``); it returns the :class:`~matplotlib.figure.Figure`
(its panels are ``fig.axes``). Angles are shown in degrees, σ in deg/s, time in s.

=========  =====================================================================
fig7       (a) θd and θt [deg], (b) F_e and F_d [N], (c) Γ_l [N·m], (d) σ [deg/s],
           (e) applied u [V] with ±u_sat
fig8       λ̂ (Block III, eq. 24) against the true λ
fig9       (a) K_P, (b) K_I, (c) K_D of eq. (39)
fig14      fig7's panels for two runs: with DO black, without DO red (as in the paper)
fig15      fig9's panels for two runs, same colours
=========  =====================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ._atomic import atomic_write
from .params import DEG_PER_RAD

__all__ = ["fig7", "fig8", "fig9", "fig14", "fig15", "save_figures"]

WITH_DO_COLOR = "black"
WITHOUT_DO_COLOR = "red"
REFERENCE_COLOR = "tab:blue"


def _new_figure(nrows: int, height_per_row: float = 1.9, width: float = 8.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.6 + height_per_row * nrows), layout="constrained")
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, list(axes)


def _axes(axes, n: int, name: str):
    if axes is None:
        return _new_figure(n)
    axes = list(np.ravel(np.asarray(axes, dtype=object))) if not hasattr(axes, "plot") else [axes]
    if len(axes) != n:
        raise ValueError(f"{name}: axes must be {n} matplotlib Axes, got {len(axes)}")
    return axes[0].figure, axes


def _desired_angle(result) -> np.ndarray:
    try:
        return np.asarray(result["theta_d"])
    except KeyError:
        from .control.trajectory import evaluate

        return evaluate(result.controller.trajectory, result.t)[0]


def _runs(result, other, labels, colors):
    runs = [(result, labels[0], colors[0])]
    if other is not None:
        runs.append((other, labels[1], colors[1]))
    return runs


def _label_panels(axes, titles):
    for ax, (letter, title) in zip(axes, titles, strict=False):
        ax.set_title(f"({letter}) {title}", loc="left", fontsize=10)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")


def _response(axes, runs, name):
    """fig7 / fig14 panels for one or two runs."""
    fig, axes = _axes(axes, 5, name)
    ref, ref_color = runs[0][0], REFERENCE_COLOR
    t0 = ref.t
    axes[0].plot(t0, _desired_angle(ref) * DEG_PER_RAD, "--", color=ref_color, lw=1.2,
                 label="θd (desired)")
    F_d = getattr(ref.controller, "desired_force", None)
    if F_d is not None:
        axes[1].plot(t0[[0, -1]], [F_d, F_d], "--", color=ref_color, lw=1.2,
                     label=f"F_d = {F_d:g} N")
    u_sat = ref.plant.motor.saturation_voltage
    for level in (u_sat, -u_sat):
        axes[4].axhline(level, color="0.6", lw=0.8, ls=":")
    for result, label, color in runs:
        t = result.t
        suffix = f" {label}" if label else ""
        axes[0].plot(t, result["tip_angle"] * DEG_PER_RAD, color=color, lw=1.0, label=f"θt{suffix}")
        axes[1].plot(t, result["contact_force"], color=color, lw=1.0, label=f"F_e{suffix}")
        axes[2].plot(t, result["coupling_torque"], color=color, lw=1.0, label=f"Γ_l{suffix}")
        axes[3].plot(t, result["sigma"] * DEG_PER_RAD, color=color, lw=1.0, label=f"σ{suffix}")
        axes[4].plot(t, result["applied_voltage"], color=color, lw=1.0, label=f"u{suffix}")
    axes[0].set_ylabel("angle [deg]")
    axes[1].set_ylabel("force [N]")
    axes[2].set_ylabel("torque [N·m]")
    axes[3].set_ylabel("σ [deg/s]")
    axes[4].set_ylabel("voltage [V]")
    _label_panels(axes, zip("abcde", ("tracking of the desired trajectory (position control)",
                                      "contact force regulation (force control)",
                                      "coupling torque", "sliding surface",
                                      "control input voltage (applied)"), strict=False))
    for ax in axes[:2]:
        ax.legend(loc="best", fontsize=8)
    if len(runs) > 1:
        for ax in axes[2:]:
            ax.legend(loc="best", fontsize=8)
    return fig


def _gains(axes, runs, name):
    fig, axes = _axes(axes, 3, name)
    for result, label, color in runs:
        for ax, key in zip(axes, ("K_P", "K_I", "K_D"), strict=False):
            ax.plot(result.t, result[key], color=color, lw=1.0, label=label or key)
    for ax, key in zip(axes, ("K_P [1/s²]", "K_I [1/s³]", "K_D [1/s]"), strict=False):
        ax.set_ylabel(key)
    _label_panels(axes, zip("abc", ("K_P convergence", "K_I convergence", "K_D convergence"),
                            strict=False))
    if len(runs) > 1:
        axes[0].legend(loc="best", fontsize=8)
    return fig


def fig7(result, other=None, *, labels=("", ""), colors=(WITH_DO_COLOR, WITHOUT_DO_COLOR),
         axes=None):
    """Fig. 7: transient response in free and constrained motion (5 panels).

    (a) θd (dashed) and the true tip angle θt [deg]; (b) true contact force F_e and F_d
    [N]; (c) coupling torque Γ_l [N·m]; (d) sliding surface σ [deg/s]; (e) applied
    voltage u [V] with the ±u_sat limits dotted. ``other`` adds a second run
    (see :func:`fig14`). ``axes``: 5 Axes to draw into.
    """
    return _response(axes, _runs(result, other, labels, colors), "fig7")


def fig8(result, other=None, *, labels=("", ""), colors=(WITH_DO_COLOR, WITHOUT_DO_COLOR),
         ax=None):
    """Fig. 8: the contact-length estimate λ̂ (eq. 24) against the true λ, and the first contact."""
    fig, (ax,) = _axes(ax, 1, "fig8")
    for result_i, label, color in _runs(result, other, labels, colors):
        ax.plot(result_i.t, result_i["lambda_hat"], color=color, lw=1.2,
                label=f"λ̂ {label}".strip())
    lam = result.plant.environment.contact_ratio
    ax.axhline(lam, color=REFERENCE_COLOR, ls="--", lw=1.2, label=f"true λ = {lam:g}")
    t_c = result.contact_time
    if np.isfinite(t_c):
        ax.axvline(t_c, color="0.5", ls=":", lw=1.0, label=f"first contact {t_c:.3f} s")
    ax.set_ylabel("contact ratio λ [-]")
    ax.set_xlabel("time [s]")
    ax.set_title("Estimation of the contact point length", loc="left", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig


def fig9(result, other=None, *, labels=("", ""), colors=(WITH_DO_COLOR, WITHOUT_DO_COLOR),
         axes=None):
    """Fig. 9: convergence of the adaptive PID gains K_P, K_I, K_D (eq. 39), 3 panels."""
    return _gains(axes, _runs(result, other, labels, colors), "fig9")


def fig14(with_do, without_do, *, axes=None):
    """Fig. 14: fig7's five panels for the runs with DO (black) and without DO (red)."""
    return _response(axes, [(with_do, "with DO", WITH_DO_COLOR),
                            (without_do, "without DO", WITHOUT_DO_COLOR)], "fig14")


def fig15(with_do, without_do, *, axes=None):
    """Fig. 15: the adaptive gains of the runs with DO (black) and without DO (red)."""
    return _gains(axes, [(with_do, "with DO", WITH_DO_COLOR),
                         (without_do, "without DO", WITHOUT_DO_COLOR)], "fig15")


def _is_result(obj) -> bool:
    return hasattr(obj, "signals") and hasattr(obj, "internals")


def _write_png(fig, path: Path, dpi: int) -> None:
    """Render to a temporary file in the same directory, then rename over ``path``."""
    def write(tmp):
        with open(tmp, "xb") as fh:
            fig.savefig(fh, format="png", dpi=dpi)

    atomic_write(path, write)


def save_figures(results, directory, *, prefix: str = "", dpi: int = 120) -> list[Path]:
    """Write figures as PNG files into ``directory`` (created if needed), atomically.

    ``results`` is one of

    * a :class:`~flexarm.sim.result.SimulationResult` → ``fig7.png``, ``fig8.png``, ``fig9.png``;
    * a pair ``(with_do, without_do)`` of results → ``fig14.png``, ``fig15.png``;
    * a mapping ``{name: Figure}`` → ``name.png`` each.

    File names get ``prefix`` in front. Each file is rendered to a temporary file in the
    same directory and renamed with :func:`os.replace`, so a reader never sees a partial
    PNG. Returns the paths written.
    """
    if _is_result(results):
        figures = {"fig7": fig7(results), "fig8": fig8(results), "fig9": fig9(results)}
    elif isinstance(results, Mapping):
        figures = dict(results)
    elif isinstance(results, Sequence) and len(results) == 2 and all(map(_is_result, results)):
        figures = {"fig14": fig14(*results), "fig15": fig15(*results)}
    else:
        raise TypeError("save_figures: results must be a SimulationResult, a pair "
                        "(with_do, without_do) of them, or a mapping of name → Figure; got "
                        f"{type(results).__name__}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures.items():
        path = directory / f"{prefix}{name}.png"
        _write_png(fig, path, dpi)
        written.append(path)
    return written
