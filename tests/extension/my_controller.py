"""A user's compiled controller, written outside the package (no flexarm file edited):
PD on the motor angle towards a fixed set-point, with its error logged."""

from typing import ClassVar

import numpy as np
from numba import njit

from flexarm.control.base import CompiledController, Internal


@njit(cache=True)
def setpoint_pd_step(k, t, y, cp, cs, out):
    e = cp[0] - y[0]  # y[0]: measured motor angle θm
    out[0] = e
    cs[0] += e  # a state, to show cs is the controller's own
    return cp[1] * e - cp[2] * y[1]


class SetpointPD(CompiledController):
    step_function: ClassVar = setpoint_pd_step
    internals: ClassVar = (Internal("setpoint_error", "rad", "θ* − θm"),)

    def __init__(self, setpoint: float, kp: float, kd: float):
        self.setpoint, self.kp, self.kd = setpoint, kp, kd

    def parameter_vector(self, plant, settings):
        return np.array([self.setpoint, self.kp, self.kd])
