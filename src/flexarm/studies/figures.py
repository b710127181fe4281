"""Figures 10–13 (and the observer comparison) of the robustness studies, from traces.

Every function takes the study's traces (an :class:`xarray.Dataset` with dimensions
``(run, time)`` and the variables of :data:`flexarm.studies.runner.TRACE_SIGNALS` and
``TRACE_INTERNALS``, SI units), the runs to draw with their labels, and optionally the
axes to draw into; it returns the :class:`matplotlib.figure.Figure`. No pyplot, no
``show()``: figures are plain objects (Agg-safe), saved with
:func:`flexarm.plots.save_figures`. Angles are shown in degrees, σ in deg/s.

=======  ===========================================================================
fig10    §6.2, k_e and v_e ±10 %, F_d = 20 N: (a) F_e, (b) Γ_l, (c) σ, (d) u
fig11    §6.3, tip mass ±50 %: (a) θd and θt, (b) F_e, (c) Γ_l, (d) u
fig12    §6.4, motor J and v ±20 %: the panels of fig11
fig13    §6.5, tip mass ±25 % with v ±10 %: the panels of fig11
fig14    §6.6, with and without the observer: (a) θt, (b) F_e, (c) Γ_l, (d) σ, (e) u
=======  ===========================================================================
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..params import DEG_PER_RAD

__all__ = ["fig10", "fig11", "fig12", "fig13", "fig14", "response"]

NOMINAL_COLOR = "black"
REFERENCE_COLOR = "tab:blue"

#: panel name → (variable, scale to display units, y label, title)
PANELS = {
    "tracking": ("tip_angle", DEG_PER_RAD, "angle [deg]",
                 "tracking of the desired trajectory (position control)"),
    "force": ("contact_force", 1.0, "force [N]", "contact force regulation (force control)"),
    "torque": ("coupling_torque", 1.0, "torque [N·m]", "coupling torque"),
    "sigma": ("sigma", DEG_PER_RAD, "σ [deg/s]", "sliding surface"),
    "voltage": ("applied_voltage", 1.0, "voltage [V]", "control input voltage (applied)"),
}


def _figure(n: int):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 0.6 + 1.9 * n), layout="constrained")
    return fig, list(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])


def _colors(n: int):
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.9, max(n, 1))]


def response(traces, runs: Sequence[int], labels: Sequence[str], panels: Sequence[str], *,
             nominal: int | None = None, desired_force: float | None = None,
             saturation: float | None = None, title: str = "", axes=None):
    """Draw ``panels`` (names of :data:`PANELS`) for the given runs of ``traces``.

    ``nominal`` (a run number) is drawn black and thicker; ``desired_force`` and
    ``saturation`` add the F_d line and the ±u_sat limits. ``axes``: as many Axes as
    panels, to draw into.
    """
    if axes is None:
        fig, axes = _figure(len(panels))
    else:
        axes = list(np.ravel(np.asarray(axes, dtype=object))) if not hasattr(axes, "plot") \
            else [axes]
        if len(axes) != len(panels):
            raise ValueError(f"axes: need {len(panels)} Axes, got {len(axes)}")
        fig = axes[0].figure
    if len(runs) != len(labels):
        raise ValueError(f"runs and labels differ in length ({len(runs)} vs {len(labels)})")
    t = np.asarray(traces["time"])
    others = [r for r in runs if r != nominal]
    colors = dict(zip(others, _colors(len(others)), strict=True))
    order = [r for r in runs if r != nominal] + ([nominal] if nominal in runs else [])
    label_of = dict(zip(runs, labels, strict=True))
    for ax, name in zip(axes, panels, strict=True):
        var, scale, ylabel, _ = PANELS[name]
        if name == "tracking":
            ref = runs[0] if nominal is None else nominal
            ax.plot(t, np.asarray(traces["theta_d"].sel(run=ref)) * DEG_PER_RAD, "--",
                    color=REFERENCE_COLOR, lw=1.2, label="θd (desired)")
        if name == "force" and desired_force is not None:
            ax.axhline(desired_force, color=REFERENCE_COLOR, ls="--", lw=1.2,
                       label=f"F_d = {desired_force:g} N")
        if name == "voltage" and saturation is not None:
            for level in (saturation, -saturation):
                ax.axhline(level, color="0.6", lw=0.8, ls=":")
        for r in order:
            y = np.asarray(traces[var].sel(run=r)) * scale
            is_nom = r == nominal
            ax.plot(t, y, color=NOMINAL_COLOR if is_nom else colors[r], lw=1.4 if is_nom else 1.0,
                    label=label_of[r])
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax, letter, name in zip(axes, "abcdefgh", panels, strict=False):
        ax.set_title(f"({letter}) {PANELS[name][3]}", loc="left", fontsize=10)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(loc="best", fontsize=7)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


_STUDY_PANELS = ("tracking", "force", "torque", "voltage")


def fig10(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None):
    """Fig. 10: ±10 % k_e and v_e at F_d = 20 N — (a) F_e, (b) Γ_l, (c) σ, (d) u."""
    return response(traces, runs, labels, ("force", "torque", "sigma", "voltage"),
                    nominal=nominal, desired_force=desired_force, saturation=saturation,
                    title="Fig. 10: environment k_e, v_e ±10 % (F_d = 20 N)", axes=axes)


def fig11(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None):
    """Fig. 11: tip mass ±50 % — (a) θd, θt, (b) F_e, (c) Γ_l, (d) u."""
    return response(traces, runs, labels, _STUDY_PANELS, nominal=nominal,
                    desired_force=desired_force, saturation=saturation,
                    title="Fig. 11: tip mass m ±50 %", axes=axes)


def fig12(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None):
    """Fig. 12: motor inertia J and viscous friction v ±20 % — the panels of fig11."""
    return response(traces, runs, labels, _STUDY_PANELS, nominal=nominal,
                    desired_force=desired_force, saturation=saturation,
                    title="Fig. 12: motor J and v ±20 %", axes=axes)


def fig13(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None):
    """Fig. 13: tip mass ±25 % with viscous friction ±10 % — the panels of fig11."""
    return response(traces, runs, labels, _STUDY_PANELS, nominal=nominal,
                    desired_force=desired_force, saturation=saturation,
                    title="Fig. 13: tip mass ±25 % and v ±10 %", axes=axes)


def fig14(traces, runs, labels, *, nominal=None, desired_force=20.0, saturation=10.0,
          axes=None):
    """Fig. 14 (§6.6): with DO (nominal, black) and without — five panels with σ."""
    return response(traces, runs, labels, ("tracking", "force", "torque", "sigma", "voltage"),
                    nominal=nominal, desired_force=desired_force, saturation=saturation,
                    title="Fig. 14: APIDSMC with and without the disturbance observer",
                    axes=axes)
