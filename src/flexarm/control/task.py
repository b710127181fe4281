"""The task every force controller is given: the paper's evaluation hands each the same.

:class:`ForceTask` is the desired trajectory θd(t) of free motion (eq. 56 by default) and the
desired contact force F_d; :class:`ImpedanceTask` adds Block II's target impedance
(eq. 20, with k_p from eq. 23 and the ratios k_d/k_p, k_m/k_p). Controllers inherit the one
they use, so "the same task" means the same fields in every controller's scenario table.
"""

from __future__ import annotations

from pydantic import Field

from .._validation import Frozen
from ..params import preset_table
from .trajectory import PaperTrajectory, Trajectory

_PAPER = preset_table("paper")


class ForceTask(Frozen):
    """Free-motion trajectory and desired contact force."""

    trajectory: Trajectory = Field(default_factory=PaperTrajectory, discriminator="kind")
    desired_force: float = Field(_PAPER["F_d"], gt=0, description="F_d [N]")


class ImpedanceTask(ForceTask):
    """:class:`ForceTask` with the target impedance of Block II."""

    impedance_angle: float = Field(_PAPER["theta_d"], description="θd in eq. (23) [rad]")
    damping_ratio: float = Field(1.0 / 3.0, gt=0, description="k_d/k_p [s]")
    mass_ratio: float = Field(1.0 / 100.0, gt=0, description="k_m/k_p [s²]")
