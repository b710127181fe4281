"""Open loop: a recorded voltage played back, sample by sample (zero-order hold).

The controller of an identification (:mod:`flexarm.identification`): the log's voltage u_k is
applied over [t_k, t_{k+1}) exactly as a rig's amplifier held it, so a log simulates
against any candidate plant through the same engine as every closed loop.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import ConfigDict, Field, field_validator

from .._jit import INLINE_IN_LANES, njit
from .._scalar import min2
from .._validation import Frozen
from .base import CompiledController


@njit(cache=True, inline=INLINE_IN_LANES)
def replay_step(k, t, y, cp, cs, out):
    """u_k = cp[k] (the last value past the end of the record)."""
    return cp[min2(k, cp.shape[0] - 1)]


class VoltageReplay(Frozen, CompiledController):
    """Plays ``voltage`` (one value per sample of the simulation's sample time) back."""

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)
    step_function: ClassVar = replay_step
    voltage: np.ndarray = Field(description="u_k [V], k = 0, 1, …: one per sample")

    @field_validator("voltage", mode="before")
    @classmethod
    def _finite(cls, value):
        u = np.ascontiguousarray(value, dtype=float).ravel()
        if u.size == 0:
            raise ValueError("voltage: an empty record")
        bad = np.flatnonzero(~np.isfinite(u))
        if bad.size:
            raise ValueError(f"voltage[{bad[0]}] = {u[bad[0]]!r}: must be finite")
        return u

    def parameter_vector(self, plant, settings) -> np.ndarray:
        return self.voltage
