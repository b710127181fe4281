"""Reference trajectories θd(t), compiled, with the velocity and acceleration.

Every trajectory is, for the compiled code, a piecewise quadratic: a float64 vector ``tr``
of length :data:`NTRAJ` holding the number of pieces n (≤ :data:`MAX_PIECES`), then per
piece j its start time t_j and coefficients (a_j, b_j, c_j) in the local time τ = t − t_j:

    θd = a_j + b_j τ + c_j τ²,  θ̇d = b_j + 2 c_j τ,  θ̈d = 2 c_j     for t_j ≤ t < t_{j+1}

(the first piece also holds before t_0, the last after its start). The specs below —
``constant``, ``paper`` (eq. 56), ``ramp`` and ``piecewise`` (any pieces of your own) — only
produce pieces, so a new trajectory needs no compiled code and no kind to dispatch on.
"""

from __future__ import annotations

import itertools
import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from .._jit import INLINE_IN_LANES, njit
from .._memo import by_identity
from .._validation import Frozen

#: the most pieces a trajectory may have
MAX_PIECES = 8
NTRAJ = 1 + 4 * MAX_PIECES

_D2R = math.pi / 180.0


@njit(cache=True, inline=INLINE_IN_LANES)
def _later_piece(tr, i, t, piece):
    """``piece`` = (start, a, b, c, first) replaced by piece i when it exists and has
    started at t (a select, no branch)."""
    ts, a, b, c, first = piece
    n, ts_i, a_i, b_i, c_i = tr[0], tr[1 + 4 * i], tr[2 + 4 * i], tr[3 + 4 * i], tr[4 + 4 * i]
    take = (i < n) & (t >= ts_i)  # every load before the selects: none under a branch
    return (ts_i if take else ts, a_i if take else a, b_i if take else b,
            c_i if take else c, np.bool_(False) if take else first)


@njit(cache=True, inline=INLINE_IN_LANES)
def trajectory(tr, t):
    """(θd, θ̇d, θ̈d) at time t of the piecewise quadratic ``tr``.

    The piece is the last whose start is ≤ t (starts increase, :func:`from_pieces`),
    picked by selects over the MAX_PIECES slots, written out (no loop, no load at a
    computed index: in the lockstep batch's lane loop it vectorises)."""
    # np.int64 / np.bool_, not literals: each literal would be a specialisation of its own
    piece = (tr[1], tr[2], tr[3], tr[4], np.bool_(True))  # first: t in (or before) piece 0
    piece = _later_piece(tr, np.int64(1), t, piece)
    piece = _later_piece(tr, np.int64(2), t, piece)
    piece = _later_piece(tr, np.int64(3), t, piece)
    piece = _later_piece(tr, np.int64(4), t, piece)
    piece = _later_piece(tr, np.int64(5), t, piece)
    piece = _later_piece(tr, np.int64(6), t, piece)
    piece = _later_piece(tr, np.int64(7), t, piece)
    ts, a, b, c, first = piece
    before = first & (t < ts)  # before the first piece: its value at its start, at rest
    tau = t - ts
    q, dq, ddq = a + b * tau + c * tau * tau, b + 2.0 * c * tau, 2.0 * c
    return (a if before else q), (0.0 if before else dq), (0.0 if before else ddq)


assert MAX_PIECES == 8, "trajectory() picks among exactly MAX_PIECES pieces"


def from_pieces(pieces) -> np.ndarray:
    """The compiled vector of pieces [(t_start, a, b, c), ...] (start times increasing)."""
    pieces = [tuple(map(float, p)) for p in pieces]
    if not 1 <= len(pieces) <= MAX_PIECES:
        raise ValueError(f"a trajectory has 1 to {MAX_PIECES} pieces, got {len(pieces)}")
    starts = [p[0] for p in pieces]
    if any(not math.isfinite(v) for p in pieces for v in p[1:]) or any(
            not b > a for a, b in itertools.pairwise(starts)):
        raise ValueError(f"pieces must be finite with increasing start times, got {pieces}")
    tr = np.zeros(NTRAJ)
    tr[0] = len(pieces)
    for j, p in enumerate(pieces):
        tr[1 + 4 * j: 5 + 4 * j] = p
    return tr


def constant(angle: float) -> np.ndarray:
    return from_pieces([(0.0, angle, 0.0, 0.0)])


def paper_pieces(scale: float = _D2R) -> list[tuple[float, float, float, float]]:
    """Eq. (56) in local time: 5t² (0–1 s), 10t − 5 (1–3 s), 10(4t − t²/2) − 50 (3–4 s), 30
    after (degrees, times ``scale``)."""
    g = scale
    return [(0.0, 0.0, 0.0, 5.0 * g), (1.0, 5.0 * g, 10.0 * g, 0.0),
            (3.0, 25.0 * g, 10.0 * g, -5.0 * g), (4.0, 30.0 * g, 0.0, 0.0)]


def paper(scale: float = _D2R) -> np.ndarray:
    """Eq. (56): 0 → 30° with contact at θd(3 s) = 25° (scale: output units per degree)."""
    return from_pieces(paper_pieces(scale))


def ramp(start: float, end: float, t_start: float, t_end: float) -> np.ndarray:
    if not all(map(math.isfinite, (start, end, t_start, t_end))):
        raise ValueError(f"ramp: all of start, end, t_start, t_end must be finite, got "
                         f"{(start, end, t_start, t_end)}")
    if not t_end > t_start:
        raise ValueError(f"ramp: t_end = {t_end!r} must be > t_start = {t_start!r}")
    rate = (end - start) / (t_end - t_start)
    return from_pieces([(t_start, start, rate, 0.0), (t_end, end, 0.0, 0.0)])


# --------------------------------------------------------------------------- specs


class ConstantTrajectory(Frozen):
    """θd(t) = angle."""

    kind: Literal["constant"] = "constant"
    angle: float = Field(0.0, description="θd [rad]")

    @by_identity()
    def vector(self) -> np.ndarray:
        return constant(self.angle)


class PaperTrajectory(Frozen):
    """Eq. (56): 5t² (0–1 s), 10t − 5 (1–3 s), 10(4t − t²/2) − 50 (3–4 s), 30° after, in degrees."""

    kind: Literal["paper"] = "paper"
    scale: float = Field(_D2R, gt=0, description="output units per degree (π/180: radians)")

    @by_identity()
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

    @by_identity()
    def vector(self) -> np.ndarray:
        return ramp(self.start, self.end, self.t_start, self.t_end)


class PiecewiseTrajectory(Frozen):
    """Any piecewise quadratic θd: pieces (t_start [s], a [rad], b [rad/s], c [rad/s²]) with
    θd = a + b τ + c τ², τ = t − t_start, each holding until the next starts."""

    kind: Literal["piecewise"] = "piecewise"
    pieces: list[tuple[float, float, float, float]] = Field(
        description="(t_start [s], a [rad], b [rad/s], c [rad/s²]) per piece")

    @model_validator(mode="after")
    def _valid(self):
        from_pieces(self.pieces)
        return self

    @by_identity()
    def vector(self) -> np.ndarray:
        return from_pieces(self.pieces)


Trajectory = ConstantTrajectory | PaperTrajectory | RampTrajectory | PiecewiseTrajectory


def evaluate(spec, t):
    """(θd, θ̇d, θ̈d) arrays of a trajectory spec at times t (for plots and metrics)."""
    vec = spec.vector()
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.array([trajectory(vec, float(ti)) for ti in t])
    return out[:, 0], out[:, 1], out[:, 2]
