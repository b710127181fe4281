"""A PD position controller on the motor angle — the engine's first closed loop."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from .._validation import Frozen
from .base import CompiledController, Internal
from .basic import PD_NP, hold_step, pd_step, tick_step
from .trajectory import ConstantTrajectory, Trajectory


class PDController(Frozen, CompiledController):
    """u = k_p(θd − θm) + k_d(θ̇d − θ̇m), θm the measured motor angle."""

    step_function: ClassVar = pd_step
    kp: float = Field(ge=0, description="proportional gain [V/rad]")
    kd: float = Field(ge=0, description="derivative gain [V·s/rad]")
    trajectory: Trajectory = Field(default_factory=ConstantTrajectory, discriminator="kind")

    internals: ClassVar[tuple[Internal, ...]] = (
        Internal("theta_ref", "rad", "reference angle θd"),
        Internal("error", "rad", "error θd − θm"))

    def parameter_vector(self, plant, settings) -> np.ndarray:
        cp = np.zeros(PD_NP)
        cp[0] = self.kp
        cp[1] = self.kd
        cp[2:] = self.trajectory.vector()
        return cp


class HoldVoltage(Frozen, CompiledController):
    """Open loop: the same voltage at every sample (u = 0 lets the arm move freely)."""

    step_function: ClassVar = hold_step
    voltage: float = Field(0.0, description="[V]")

    def parameter_vector(self, plant, settings) -> np.ndarray:
        return np.array([self.voltage])


class TickRamp(Frozen, CompiledController):
    """u_k = slope·k — the sample-and-hold convention test signal."""

    step_function: ClassVar = tick_step
    slope: float = Field(1.0, description="[V per sample]")

    def parameter_vector(self, plant, settings) -> np.ndarray:
        return np.array([self.slope])
