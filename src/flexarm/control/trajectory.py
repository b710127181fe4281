"""Reference trajectories θd(t), compiled, with the velocity and acceleration.

A trajectory is a float64 vector ``tr`` of length :data:`NTRAJ`; ``tr[0]`` is the kind.

======  ==============  ==================================================
kind    name            parameters (SI)
======  ==============  ==================================================
0       constant        tr[1] = angle [rad]
1       paper (56)      tr[1] = output units per degree (π/180 for SI): 5t², 10t − 5, …
2       ramp            tr[1] θ0, tr[2] θ1 [rad], tr[3] t0, tr[4] t1 [s] (linear in between)
======  ==============  ==================================================
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from .._jit import njit
from .._validation import Frozen

NTRAJ = 5
TRAJ_CONSTANT = 0
TRAJ_PAPER = 1
TRAJ_RAMP = 2

_D2R = math.pi / 180.0


@njit(cache=True, inline="always")
def trajectory(tr, t):
    """(θd, θ̇d, θ̈d) at time t."""
    kind = int(tr[0])
    if kind == TRAJ_PAPER:  # eq. (56), in degrees, times tr[1]
        g = tr[1]
        if t < 0.0:
            return 0.0, 0.0, 0.0
        if t < 1.0:
            return 5.0 * t * t * g, 10.0 * t * g, 10.0 * g
        if t < 3.0:
            return (10.0 * t - 5.0) * g, 10.0 * g, 0.0
        if t < 4.0:
            return (10.0 * (4.0 * t - 0.5 * t * t) - 50.0) * g, 10.0 * (4.0 - t) * g, -10.0 * g
        return 30.0 * g, 0.0, 0.0
    if kind == TRAJ_RAMP:
        th0 = tr[1]
        th1 = tr[2]
        t0 = tr[3]
        t1 = tr[4]
        if t <= t0:
            return th0, 0.0, 0.0
        if t >= t1:
            return th1, 0.0, 0.0
        rate = (th1 - th0) / (t1 - t0)
        return th0 + rate * (t - t0), rate, 0.0
    return tr[1], 0.0, 0.0


def constant(angle: float) -> np.ndarray:
    return np.array([TRAJ_CONSTANT, angle, 0.0, 0.0, 0.0])


def paper(scale: float = _D2R) -> np.ndarray:
    """Eq. (56): 0 → 30° with contact at θd(3 s) = 25° (scale: output units per degree)."""
    return np.array([TRAJ_PAPER, scale, 0.0, 0.0, 0.0])


def ramp(start: float, end: float, t_start: float, t_end: float) -> np.ndarray:
    if not all(map(math.isfinite, (start, end, t_start, t_end))):
        raise ValueError(f"ramp: all of start, end, t_start, t_end must be finite, got "
                         f"{(start, end, t_start, t_end)}")
    if not t_end > t_start:
        raise ValueError(f"ramp: t_end = {t_end!r} must be > t_start = {t_start!r}")
    return np.array([TRAJ_RAMP, start, end, t_start, t_end])


# --------------------------------------------------------------------------- specs


class ConstantTrajectory(Frozen):
    """θd(t) = angle."""

    kind: Literal["constant"] = "constant"
    angle: float = Field(0.0, description="θd [rad]")

    def vector(self) -> np.ndarray:
        return constant(self.angle)


class PaperTrajectory(Frozen):
    """Eq. (56): 5t² (0–1 s), 10t − 5 (1–3 s), 10(4t − t²/2) − 50 (3–4 s), 30° after, in degrees."""

    kind: Literal["paper"] = "paper"
    scale: float = Field(_D2R, gt=0, description="output units per degree (π/180: radians)")

    def vector(self) -> np.ndarray:
        return paper(self.scale)


class RampTrajectory(Frozen):
    """Linear move from ``start`` at ``t_start`` to ``end`` at ``t_end``, constant outside."""

    kind: Literal["ramp"] = "ramp"
    start: float = Field(0.0, description="θd before t_start [rad]")
    end: float = Field(description="θd after t_end [rad]")
    t_start: float = Field(0.0, ge=0, description="[s]")
    t_end: float = Field(description="[s]")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.t_end > self.t_start:
            raise ValueError(f"t_end = {self.t_end!r} must be > t_start = {self.t_start!r}")
        return self

    def vector(self) -> np.ndarray:
        return ramp(self.start, self.end, self.t_start, self.t_end)


Trajectory = ConstantTrajectory | PaperTrajectory | RampTrajectory


def evaluate(spec, t):
    """(θd, θ̇d, θ̈d) arrays of a trajectory spec at times t (for plots and metrics)."""
    vec = spec.vector()
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.array([trajectory(vec, float(ti)) for ti in t])
    return out[:, 0], out[:, 1], out[:, 2]
