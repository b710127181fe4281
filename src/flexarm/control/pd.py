"""A PD position controller on the motor angle — the engine's first closed loop."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from .._validation import Frozen
from ..params import preset_table
from .base import CompiledController, Internal
from .basic import PD_NP, hold_step, pd_step, tick_step
from .trajectory import ConstantTrajectory, Trajectory

#: a scenario's PD gains when it gives none: stiff enough to follow eq. (56) to within a
#: few degrees on the paper's arm, soft enough not to sit at ±10 V (the tests' PD)
SCENARIO_GAINS = {"kp": 200.0, "kd": 20.0}


class PDController(Frozen, CompiledController):
    """u = k_p(θd − θm) + k_d(θ̇d − θ̇m), θm the measured motor angle.

    A position controller: it follows θd(t) and pushes into the surface only as far as
    its error lets it. ``desired_force`` is the task it is judged against (the metrics'
    e_f and the run's verdict), not used by the law. In a scenario
    (``[controller] kind = "pd"`` or ``--set controller.kind=pd``) its defaults are
    :data:`SCENARIO_GAINS`, the paper's trajectory (eq. 56) and the preset's F_d.
    """

    step_function: ClassVar = pd_step
    kp: float = Field(ge=0, description="proportional gain [V/rad]")
    kd: float = Field(ge=0, description="derivative gain [V·s/rad]")
    trajectory: Trajectory = Field(default_factory=ConstantTrajectory, discriminator="kind")
    desired_force: float | None = Field(
        None, gt=0, description="the task's F_d [N], for the metrics and verdicts only")

    internals: ClassVar[tuple[Internal, ...]] = (
        Internal("theta_ref", "rad", "reference angle θd"),
        Internal("error", "rad", "error θd − θm"))

    @classmethod
    def preset_defaults(cls, preset: str) -> dict:
        """The scenario defaults: :data:`SCENARIO_GAINS`, θd(t) of eq. (56) and F_d."""
        return {**SCENARIO_GAINS, "trajectory": {"kind": "paper"},
                "desired_force": preset_table(preset)["F_d"]}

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
