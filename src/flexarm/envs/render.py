"""``render()``: the arm, the surface and the contact force, drawn with Matplotlib.

A drawing, not the model's exact shape: the link is the curve through the hub (at θm), the
contact point λl (at θc) and the tip (at θt), the static cantilever shape of eq. (14)
between them; the surface a wall at its current angle θe + s (s: its deflection, which
relaxes after a separation); the force F_e an arrow at the contact point, its length F_e/F_d
times a fifth of the link; θd a dashed ray.
"""

from __future__ import annotations

import math

import numpy as np

from ..plant.layout import Y_FE, Y_THC, Y_THM, Y_THT
from ..plant.model import model_of

#: the frame's size [inch] and resolution [dpi]: 400 × 400 pixels
FIGSIZE, DPI = 4.0, 100


def link_shape(thm: float, thc: float, tht: float, lam: float, n: int = 40) -> np.ndarray:
    """(n, 2) points of the link from the hub to the tip, unit length, through θm at the
    hub, θc at λ and θt at the tip (angles [rad])."""
    s = np.linspace(0.0, 1.0, n)
    shape = s * (3.0 - s) / (lam * (3.0 - lam))  # the free static shape, 1 at λ
    inner = thm + shape * (thc - thm)
    outer = thc + (s - lam) / (1.0 - lam) * (tht - thc) if lam < 1.0 else inner
    ang = np.where(s <= lam, inner, outer)
    return np.column_stack([s * np.cos(ang), s * np.sin(ang)])


class ArmDrawing:
    """Frames of arm i of an :class:`~flexarm.envs.arms.Arms`: an RGB array, or (human)
    a Matplotlib window updated in place."""

    def __init__(self, arms, human: bool = False):
        self.arms = arms
        self.human = human
        if human:
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=(FIGSIZE, FIGSIZE), dpi=DPI)
            self.fig.show(warn=False)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(FIGSIZE, FIGSIZE), dpi=DPI)
            FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))

    def draw(self, i: int):
        arms, ax = self.arms, self.ax
        y, p = arms.Y[i], arms.plants[i]
        lam = p.environment.contact_ratio
        t = arms.K[i] * arms.settings.sample_time
        thd = float(arms.OBS[i, -1])
        ax.clear()
        ax.set_xlim(-0.25, 1.15)
        ax.set_ylim(-0.45, 0.95)
        ax.set_aspect("equal")
        ax.axis("off")
        ths = p.environment.surface_angle + _surface_deflection(arms, i)
        r = np.array([lam - 0.25, 1.1])
        ax.plot(r * math.cos(ths), r * math.sin(ths), color="0.3", lw=4, solid_capstyle="butt")
        ax.plot([0, 1.1 * math.cos(thd)], [0, 1.1 * math.sin(thd)], ls="--", color="tab:green",
                lw=1)
        pts = link_shape(y[Y_THM], y[Y_THC], y[Y_THT], lam)
        ax.plot(pts[:, 0], pts[:, 1], color="tab:blue", lw=3)
        ax.plot([0], [0], "o", color="k", ms=10)
        ax.plot(pts[-1:, 0], pts[-1:, 1], "o", color="tab:blue", ms=7)
        fe = float(y[Y_FE])
        if fe != 0.0 and math.isfinite(fe):
            c = (lam * math.cos(y[Y_THC]), lam * math.sin(y[Y_THC]))
            n = (-math.sin(y[Y_THC]), math.cos(y[Y_THC]))  # along +θ: into the surface
            size = 0.2 * fe / arms.F_d
            ax.arrow(c[0], c[1], size * n[0], size * n[1], width=0.012, color="tab:red",
                     length_includes_head=True)
        ax.text(-0.2, 0.88, f"t = {t:.2f} s   F_e = {fe:.1f} N (F_d = {arms.F_d:g} N)\n"
                f"θt = {math.degrees(y[Y_THT]):.1f}°   θd = {math.degrees(thd):.1f}°",
                fontsize=9, va="top")
        self.fig.canvas.draw()
        if self.human:
            self.fig.canvas.flush_events()
            return None
        return np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self):
        if self.human:
            import matplotlib.pyplot as plt

            plt.close(self.fig)


def _surface_deflection(arms, i: int) -> float:
    """The surface's deflection θs − θe of arm i [rad]: its state slot named "s" (the
    lumped model's X_S, the beam's last), 0 for a link model without one."""
    names = model_of(arms.P[i]).state_names(arms.P[i])
    return float(arms.X[i, names.index("s")]) if "s" in names else 0.0
