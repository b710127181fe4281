"""The paper's figures (Figs. 7–15), one function each, from results or study traces.

Agg-safe by construction: figures are :class:`matplotlib.figure.Figure` objects made
without :mod:`matplotlib.pyplot`, so no GUI backend is touched, nothing global is
registered and nothing needs closing; :func:`save_figures` renders them to PNG.

Figs. 7–9 take one result (or two for the comparisons) and, optionally, the axes to draw
into (``ax=`` or ``axes=``); Figs. 10–13 take a study's traces (an :class:`xarray.Dataset`
with dimensions ``(run, time)``, :data:`flexarm.studies.runner.TRACE_SIGNALS` and
``TRACE_INTERNALS``), the runs to draw and their labels; Fig. 14 takes either two results
(with and without the observer) or traces. Every function returns the
:class:`~matplotlib.figure.Figure` (its panels are ``fig.axes``); every one draws through
the same panel drawer (:func:`response`), results and traces alike seen as
:class:`RunView`. Angles are shown in degrees, σ in deg/s, time in s.

Every figure a function makes (not the axes it is given) carries its scenario — λ, F_d,
the controller's kind and the observer on/off — in a small grey line in the bottom-right
corner (:func:`stamp`, the one helper for every figure of flexarm; study traces name their
base scenario with ``scenario=``).

=========  =====================================================================
fig7       (a) θd and θt [deg], (b) F_e and F_d [N], (c) Γ_l [N·m], (d) σ [deg/s],
           (e) applied u [V] with ±u_sat
fig8       λ̂ (Block III, eq. 24) against the true λ
fig9       (a) K_P, (b) K_I, (c) K_D of eq. (39)
fig10      §6.2, k_e and v_e ±10 %, F_d = 20 N: (a) F_e, (b) Γ_l, (c) σ, (d) u
fig11      §6.3, tip mass ±50 %: (a) θd and θt, (b) F_e, (c) Γ_l, (d) u
fig12      §6.4, motor J and v ±20 %: the panels of fig11
fig13      §6.5, tip mass ±25 % with v ±10 %: the panels of fig11
fig14      fig7's panels for two runs: with DO black, without DO red (as in the paper)
fig15      fig9's panels for two runs, same colours
=========  =====================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .._atomic import atomic_write
from ..control.registry import name_of
from ..errors import ParameterError
from ..params import DEG_PER_RAD

__all__ = ["RunView", "fig7", "fig8", "fig9", "fig10", "fig11", "fig12", "fig13", "fig14",
           "fig15", "response", "save_figures", "scenario_stamp", "stamp"]

WITH_DO_COLOR = "black"
WITHOUT_DO_COLOR = "red"
REFERENCE_COLOR = "tab:blue"


STAMP_GID = "scenario-stamp"


def _distinct(values) -> list:
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def _controller_kind(controller) -> str:
    try:
        return name_of(type(controller))
    except ParameterError:  # an unregistered class: its own name
        return type(controller).__name__


def _observer(controller) -> str:
    on = getattr(controller, "observer", None)
    return "no DO" if on is None else "DO on" if on else "DO off"


def scenario_stamp(*sources, prefix: str = "") -> str:
    """One line naming the scenario of ``sources`` (results or scenarios: anything with
    ``.plant`` and ``.controller``): λ, F_d, controller kind, DO on/off; a value that differs
    between the sources is listed as ``a / b``."""
    def field_(values, fmt):
        return " / ".join(fmt(v) for v in _distinct(values))

    plants = [s.plant for s in sources]
    ctrls = [s.controller for s in sources]
    parts = [f"λ = {field_((p.environment.contact_ratio for p in plants), '{:g}'.format)}"]
    forces = [getattr(c, "desired_force", None) for c in ctrls]
    if any(f is not None for f in forces):
        parts.append("F_d = " + field_(forces, lambda f: "–" if f is None else f"{f:g}") + " N")
    parts.append(field_(map(_controller_kind, ctrls), str))
    parts.append(field_(map(_observer, ctrls), str))
    return prefix + ", ".join(parts)


def stamp(fig, *sources, prefix: str = ""):
    """Write :func:`scenario_stamp` of ``sources`` into the bottom-right corner of ``fig``
    (outside the axes: the bottom row beside the x label); ``prefix`` alone without
    sources; nothing without either."""
    sources = tuple(s for s in sources if s is not None)
    text = scenario_stamp(*sources, prefix=prefix) if sources else prefix.rstrip(": ")
    if text:
        fig.text(0.995, 0.004, text, ha="right", va="bottom", fontsize=6.5, color="0.35",
                 gid=STAMP_GID)
    return fig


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
        from ..control.trajectory import evaluate  # deferred: numba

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


#: panel name → (signal, scale to display units, symbol, y label, title)
PANELS = {
    "tracking": ("tip_angle", DEG_PER_RAD, "θt", "angle [deg]",
                 "tracking of the desired trajectory (position control)"),
    "force": ("contact_force", 1.0, "F_e", "force [N]",
              "contact force regulation (force control)"),
    "torque": ("coupling_torque", 1.0, "Γ_l", "torque [N·m]", "coupling torque"),
    "sigma": ("sigma", DEG_PER_RAD, "σ", "σ [deg/s]", "sliding surface"),
    "voltage": ("applied_voltage", 1.0, "u", "voltage [V]", "control input voltage (applied)"),
}
RESPONSE_PANELS = ("tracking", "force", "torque", "sigma", "voltage")
STUDY_PANELS = ("tracking", "force", "torque", "voltage")
NOMINAL_COLOR = "black"


class RunView:
    """One run to draw: a result, or one run of a study's traces (same signal names)."""

    def __init__(self, data, run=None):
        self._data, self._run = data, run

    @property
    def t(self) -> np.ndarray:
        return np.asarray(self._data.t if self._run is None else self._data["time"])

    def __getitem__(self, name: str) -> np.ndarray:
        if self._run is None:
            return np.asarray(self._data[name])
        return np.asarray(self._data[name].sel(run=self._run))

    def desired_angle(self) -> np.ndarray:
        return _desired_angle(self._data) if self._run is None else self["theta_d"]


def response(runs, panels=RESPONSE_PANELS, *, desired_force=None, saturation=None, title="",
             axes=None, name="response", reference=None):
    """Draw ``panels`` (names of :data:`PANELS`) for ``runs``: (RunView, label, colour,
    line width[, line style]) each, drawn in order; θd of the tracking panel is the
    ``reference`` run's (default the first). ``desired_force`` and ``saturation`` add the
    F_d line and the ±u_sat limits; ``axes``: as many Axes as panels, to draw into."""
    fig, axes = _axes(axes, len(panels), name)
    ref = reference if reference is not None else runs[0][0]
    for ax, panel in zip(axes, panels, strict=True):
        signal, scale, symbol, ylabel, _ = PANELS[panel]
        if panel == "tracking":
            ax.plot(ref.t, ref.desired_angle() * DEG_PER_RAD, "--", color=REFERENCE_COLOR,
                    lw=1.2, label="θd (desired)")
        if panel == "force" and desired_force is not None:
            ax.plot(ref.t[[0, -1]], [desired_force, desired_force], "--", color=REFERENCE_COLOR,
                    lw=1.2, label=f"F_d = {desired_force:g} N")
        if panel == "voltage" and saturation is not None:
            for level in (saturation, -saturation):
                ax.axhline(level, color="0.6", lw=0.8, ls=":")
        for run, label, color, lw, *style in runs:
            try:
                values = run[signal]
            except KeyError:  # a controller without it (σ is APIDSMC's): the panel says so
                ax.text(0.5, 0.5, f"{symbol}: not logged by this controller",
                        transform=ax.transAxes, ha="center", va="center", color="0.4")
                continue
            ax.plot(run.t, values * scale, color=color, lw=lw, ls=style[0] if style else "-",
                    label=f"{symbol} {label}".strip())
        ax.set_ylabel(ylabel)
    _label_panels(axes, zip("abcdefgh", (PANELS[p][4] for p in panels), strict=False))
    # one run: the references are named in the first two panels; two runs (Fig. 14): every
    # panel; a study's many runs: one legend beside the first panel, outside the axes (inside
    # it covered the data of Figs. 10, 12, 13)
    if len(runs) > 2:
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                       fontsize=7)
    else:
        for ax in axes[:2] if len(runs) == 1 else axes:
            ax.legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def _response(axes, runs, name):
    """fig7 / fig14: the five panels for one or two results."""
    ref = runs[0][0]
    fig = response([(RunView(r), label, color, 1.0) for r, label, color in runs],
                   RESPONSE_PANELS, desired_force=getattr(ref.controller, "desired_force", None),
                   saturation=ref.plant.motor.saturation_voltage, axes=axes, name=name)
    return fig if axes is not None else stamp(fig, *(r for r, _, _ in runs))


FAILED_SUFFIX = " (task failed)"
FAILED_STYLE = "-."  # dash-dot: apart from the dashed references (θd, F_d)


def _study(traces, runs, labels, panels, *, nominal, desired_force, saturation, title, axes,
           name, scenario=None, failed=()):
    """A study's runs: the nominal black and thicker, drawn last; the others in viridis;
    runs in ``failed`` (a failed task verdict or status) dash-dotted, their label saying so;
    stamped with the ``scenario`` the runs perturb (when given)."""
    from matplotlib import colormaps

    if len(runs) != len(labels):
        raise ValueError(f"runs and labels differ in length ({len(runs)} vs {len(labels)})")
    failed = set(failed)
    label_of = {r: label + (FAILED_SUFFIX if r in failed else "")
                for r, label in zip(runs, labels, strict=True)}
    others = [r for r in runs if r != nominal]
    shades = [colormaps["viridis"](x) for x in np.linspace(0.0, 0.9, max(len(others), 1))]
    def style(r):
        return FAILED_STYLE if r in failed else "-"

    drawn = [(RunView(traces, r), label_of[r], c, 1.0, style(r))
             for r, c in zip(others, shades, strict=False)]
    reference = None
    if nominal in runs:  # drawn last, on top; the reference of θd
        reference = RunView(traces, nominal)
        drawn.append((reference, label_of[nominal], NOMINAL_COLOR, 1.4, style(nominal)))
    fig = response(drawn, panels, desired_force=desired_force, saturation=saturation,
                   title=title, axes=axes, name=name, reference=reference)
    return fig if axes is not None or scenario is None else stamp(fig, scenario,
                                                                   prefix="base scenario: ")


def _gains(axes, runs, name):
    given = axes is not None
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
    return fig if given else stamp(fig, *(r for r, _, _ in runs))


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
    given = ax is not None
    fig, (ax,) = _axes(ax, 1, "fig8")
    for result_i, label, color in _runs(result, other, labels, colors):
        try:
            lam_hat = result_i["lambda_hat"]
        except KeyError:  # a controller that does not estimate λ
            ax.text(0.5, 0.5, "λ̂: not estimated by this controller", transform=ax.transAxes,
                    ha="center", va="center", color="0.4")
            continue
        ax.plot(result_i.t, lam_hat, color=color, lw=1.2, label=f"λ̂ {label}".strip())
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
    return fig if given else stamp(fig, *(r for r, _, _ in _runs(result, other, labels, colors)))


def fig9(result, other=None, *, labels=("", ""), colors=(WITH_DO_COLOR, WITHOUT_DO_COLOR),
         axes=None):
    """Fig. 9: convergence of the adaptive PID gains K_P, K_I, K_D (eq. 39), 3 panels."""
    return _gains(axes, _runs(result, other, labels, colors), "fig9")


def fig10(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None, scenario=None, failed=()):
    """Fig. 10: ±10 % k_e and v_e at F_d = 20 N — (a) F_e, (b) Γ_l, (c) σ, (d) u."""
    return _study(traces, runs, labels, ("force", "torque", "sigma", "voltage"),
                  nominal=nominal, desired_force=desired_force, saturation=saturation,
                  title="Fig. 10: environment k_e, v_e ±10 % (F_d = 20 N)", axes=axes,
                  name="fig10", scenario=scenario, failed=failed)


def fig11(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None, scenario=None, failed=()):
    """Fig. 11: tip mass ±50 % — (a) θd, θt, (b) F_e, (c) Γ_l, (d) u."""
    return _study(traces, runs, labels, STUDY_PANELS, nominal=nominal,
                  desired_force=desired_force, saturation=saturation,
                  title="Fig. 11: tip mass m ±50 %", axes=axes, name="fig11",
                  scenario=scenario, failed=failed)


def fig12(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None, scenario=None, failed=()):
    """Fig. 12: motor inertia J and viscous friction v ±20 % — the panels of fig11."""
    return _study(traces, runs, labels, STUDY_PANELS, nominal=nominal,
                  desired_force=desired_force, saturation=saturation,
                  title="Fig. 12: motor J and v ±20 %", axes=axes, name="fig12",
                  scenario=scenario, failed=failed)


def fig13(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None, scenario=None, failed=()):
    """Fig. 13: tip mass ±25 % with viscous friction ±10 % — the panels of fig11."""
    return _study(traces, runs, labels, STUDY_PANELS, nominal=nominal,
                  desired_force=desired_force, saturation=saturation,
                  title="Fig. 13: tip mass ±25 % and v ±10 %", axes=axes, name="fig13",
                  scenario=scenario, failed=failed)


def fig14(with_do, without_do=None, labels=None, *, nominal=None, desired_force=20.0,
          saturation=10.0, axes=None, scenario=None, failed=()):
    """Fig. 14 (§6.6): fig7's five panels, with the observer (black) and without (red).

    ``fig14(with_do, without_do)`` for two results, or ``fig14(traces, runs, labels,
    nominal=...)`` for the observer study's traces (the run with DO as ``nominal``).
    """
    if not _is_result(with_do):
        return _study(with_do, without_do, labels, RESPONSE_PANELS, nominal=nominal,
                      desired_force=desired_force, saturation=saturation,
                      title="Fig. 14: APIDSMC with and without the disturbance observer",
                      axes=axes, name="fig14", scenario=scenario, failed=failed)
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


def _has_signals(result, names) -> bool:
    try:
        for name in names:
            result[name]
    except KeyError:
        return False
    return True


def save_figures(results, directory, *, prefix: str = "", dpi: int = 120) -> list[Path]:
    """Write figures as PNG files into ``directory`` (created if needed), atomically.

    ``results`` is one of

    * a :class:`~flexarm.sim.result.SimulationResult` → ``fig7.png``, ``fig8.png``, ``fig9.png``
      (Fig. 9, the adaptive gains, for a controller that logs them);
    * a pair ``(with_do, without_do)`` of results → ``fig14.png``, ``fig15.png``;
    * a mapping ``{name: Figure}`` → ``name.png`` each.

    File names get ``prefix`` in front. Each file is rendered to a temporary file in the
    same directory and renamed with :func:`os.replace`, so a reader never sees a partial
    PNG. Returns the paths written.
    """
    if _is_result(results):
        figures = {"fig7": fig7(results), "fig8": fig8(results)}
        if _has_signals(results, ("K_P", "K_I", "K_D")):  # APIDSMC's adaptive gains: another
            figures["fig9"] = fig9(results)  # controller has none to draw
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
