"""Stability map: the nonlinear closed loop swept over two true-plant parameters, with the
boundary of the linearised contact loop (:mod:`.closed_loop`) on top.

Only the **true** plant varies (the controller keeps its nominal model), each axis a factor
on a nominal value: ``J`` motor inertia, ``v`` motor viscous friction, ``m`` tip mass.
Every grid point is one run of the scenario through :func:`flexarm.sim.batch.simulate_batch`.

Per run, the nonlinear verdict:

* ``diverged``: the kernel stopped the run (status "diverged" or "failed");
* ``limit_cycle``: completed, but at ±u_sat for more than :data:`SATURATED_S` seconds or
  ending more than :data:`FORCE_TOL` · F_d away from F_d (the saturated limit cycle that
  loses contact again and again; a stable run of the paper's scenario saturates for ≤ 0.2 s);
* ``stable`` otherwise.

The linear verdict: max Re λ of the loop linearised about the contact equilibrium, with
K_P, K_I, K_D, λ̂ frozen at the settled values of the nominal run, < 0 (stable).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .closed_loop import closed_loop_affine, settled_gains, spectral_abscissa

SATURATED_S = 1.0
FORCE_TOL = 0.25
AXES = {"J": ("motor", "inertia", "J/J_nom"), "v": ("motor", "viscous_friction", "v/v_nom"),
        "m": ("link", "tip_mass", "m/m_nom")}
VERDICTS = ("stable", "limit_cycle", "diverged")


def scaled_plant(plant, factors: dict[str, float]):
    """The plant with each named parameter (:data:`AXES`) multiplied by its factor."""
    for name, f in factors.items():
        if name not in AXES:
            raise ParameterError(f"axis {name!r}: valid axes are {list(AXES)}")
        if not (math.isfinite(f) and f > 0):
            raise ParameterError(f"factor of {name} = {f!r}: must be a finite number > 0")
        group, field, _ = AXES[name]
        sub = getattr(plant, group)
        plant = plant.replace(**{group: sub.replace(**{field: getattr(sub, field) * f})})
    return plant


@dataclass(frozen=True)
class StabilityMap:
    """Verdicts on the grid (rows: y factors, columns: x factors)."""

    x: str
    y: str
    x_factors: np.ndarray
    y_factors: np.ndarray
    verdict: np.ndarray  # index into VERDICTS
    time_saturated_s: np.ndarray
    force_final_N: np.ndarray
    linear_abscissa: np.ndarray  # max Re λ [1/s], sat="band"
    linear_abscissa_outside: np.ndarray  # sat="outside"
    gains: dict
    wall_time_s: float

    @property
    def nonlinear_stable(self) -> np.ndarray:
        return self.verdict == 0

    def agreement(self, sat: str = "band") -> float:
        """Fraction of the grid where the linear and the nonlinear verdicts agree."""
        ab = self.linear_abscissa if sat == "band" else self.linear_abscissa_outside
        return float(np.mean((ab < 0) == self.nonlinear_stable))


def stability_map(s, x: str = "J", y: str = "v", *, x_factors, y_factors, gains=None,
                  threads: int | None = None) -> StabilityMap:
    """Sweep scenario ``s`` over (x, y) factors; see the module docstring."""
    from ..sim.run import run_scenario  # deferred: numba
    from ..sim.batch import simulate_batch  # deferred: numba

    xf, yf = np.asarray(x_factors, float), np.asarray(y_factors, float)
    if x == y or xf.ndim != 1 or yf.ndim != 1 or xf.size < 2 or yf.size < 2:
        raise ParameterError("stability_map: two different axes, each ≥ 2 factors")
    gains = settled_gains(run_scenario(s)) if gains is None else dict(gains)
    plants = [scaled_plant(s.plant, {x: a, y: b}) for b in yf for a in xf]
    t0 = time.perf_counter()
    batch = simulate_batch(plants, s.controller, s.sim, metric_windows=(s.metrics.t_c,
                                                                        s.metrics.t_p),
                           initials=[s.initial] * len(plants), sensors=[s.sensors] * len(plants),
                           threads=threads)
    wall = time.perf_counter() - t0
    shape = (yf.size, xf.size)
    sat_s = batch.metrics["time_saturated_s"].reshape(shape)
    force = batch.metrics["force_final_N"].reshape(shape)
    fd = s.controller.desired_force
    cycling = (sat_s > SATURATED_S) | ~(np.abs(force - fd) <= FORCE_TOL * fd)
    diverged = (batch.status != "completed").reshape(shape)
    verdict = np.where(diverged, 2, np.where(cycling, 1, 0))
    lin = {sat: np.array([spectral_abscissa(closed_loop_affine(p, s.controller, **gains,
                                                               sat=sat)[0]) for p in plants])
           .reshape(shape) for sat in ("band", "outside")}
    return StabilityMap(x=x, y=y, x_factors=xf, y_factors=yf, verdict=verdict,
                        time_saturated_s=sat_s, force_final_N=force,
                        linear_abscissa=lin["band"], linear_abscissa_outside=lin["outside"],
                        gains=gains, wall_time_s=wall)


def stability_map_figure(smap: StabilityMap, title: str = ""):
    """Nonlinear verdicts as cells, the linear boundary (max Re λ = 0) as lines on top."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.4), layout="constrained")
    ax = fig.subplots()
    cmap = ListedColormap(["#cfe8cf", "#f4b183", "#c00000"])
    X, Y = smap.x_factors, smap.y_factors
    ax.pcolormesh(X, Y, smap.verdict, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
    notes = []
    for ab, style, name in ((smap.linear_abscissa, "-", "band"),
                            (smap.linear_abscissa_outside, "--", "outside")):
        if ab.min() < 0 < ab.max():
            ax.contour(X, Y, ab, levels=[0.0], colors="black", linestyles=style)
            notes.append(f"linear boundary ({name}): {style}")
        else:
            verdict = "stable" if ab.max() < 0 else "unstable"
            notes.append(f"linear ({name}): {verdict} everywhere, max Re λ ∈ "
                         f"[{ab.min():.3g}, {ab.max():.3g}] 1/s")
    ax.plot([1.0], [1.0], marker="+", color="black", ms=12)
    ax.set_xlabel(AXES[smap.x][2])
    ax.set_ylabel(AXES[smap.y][2])
    handles = [ax.scatter([], [], marker="s", color=cmap(i), label=v) for i, v in
               enumerate(VERDICTS)]
    ax.legend(handles=handles, loc="upper right", fontsize=8, title="nonlinear")
    ax.set_title(f"{title} {X.size}×{Y.size} runs in {smap.wall_time_s:.1f} s; linear/nonlinear "
                 f"agreement {100 * smap.agreement('band'):.0f} % (band), "
                 f"{100 * smap.agreement('outside'):.0f} % (outside)", fontsize=9)
    ax.text(0.01, 0.01, "\n".join(notes), transform=ax.transAxes, fontsize=7, va="bottom",
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"})
    return fig
