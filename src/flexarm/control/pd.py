"""A PD position controller on the motor angle — the engine's first closed loop."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from .._validation import Frozen
from .base import CompiledController
from .basic import PD_INTERNALS, PD_NP
from .kinds import CTRL_HOLD, CTRL_PD, CTRL_TICK
from .trajectory import ConstantTrajectory, Trajectory


class PDController(Frozen, CompiledController):
    """u = k_p(θd − θm) + k_d(θ̇d − θ̇m), θm the measured motor angle."""

    kind: ClassVar[int] = CTRL_PD
    kp: float = Field(ge=0, description="proportional gain [V/rad]")
    kd: float = Field(ge=0, description="derivative gain [V·s/rad]")
    trajectory: Trajectory = Field(default_factory=ConstantTrajectory, discriminator="kind")

    internal_names: ClassVar[tuple[str, ...]] = PD_INTERNALS

    def parameter_vector(self, plant, settings) -> np.ndarray:
        cp = np.zeros(PD_NP)
        cp[0] = self.kp
        cp[1] = self.kd
        cp[2:] = self.trajectory.vector()
        return cp


class HoldVoltage(Frozen, CompiledController):
    """Open loop: the same voltage at every sample (u = 0 lets the arm move freely)."""

    kind: ClassVar[int] = CTRL_HOLD
    voltage: float = Field(0.0, description="[V]")

    def parameter_vector(self, plant, settings) -> np.ndarray:
        return np.array([self.voltage])


class TickRamp(Frozen, CompiledController):
    """u_k = slope·k — the sample-and-hold convention test signal."""

    kind: ClassVar[int] = CTRL_TICK
    slope: float = Field(1.0, description="[V per sample]")

    def parameter_vector(self, plant, settings) -> np.ndarray:
        return np.array([self.slope])
