"""The paper's controller with one part switched off, to isolate what that part buys.

* ``apidsmc-fixed`` (:class:`APIDSMCFixed`): adaptation off, η1 = η2 = η3 = 0 in eq. (39),
  so K_P, K_I, K_D stay at their initial values K_P(0), K_I(0), K_D(0) (Table II); the
  observer (eqs. 38–45) and Blocks II–III as in the paper.
* ``apidsmc-no-do`` (:class:`APIDSMCNoDO`): the disturbance observer off (u_n = 0,
  eq. 43), as the paper's Fig. 14 / Table III comparison.

Both are :class:`~flexarm.control.apidsmc.APIDSMC` with a different default and a check
that it is not overridden; they share its step function, so they batch together with it.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from .apidsmc import APIDSMC


class APIDSMCFixed(APIDSMC):
    """APIDSMC + DO with fixed PID gains: η1 = η2 = η3 = 0 (eq. 39 switched off)."""

    eta1: float = Field(0.0, ge=0, description="η1 of eq. (39): 0, adaptation off")
    eta2: float = Field(0.0, ge=0, description="η2 of eq. (39): 0, adaptation off")
    eta3: float = Field(0.0, ge=0, description="η3 of eq. (39): 0, adaptation off")

    @model_validator(mode="after")
    def _no_adaptation(self):
        for name in ("eta1", "eta2", "eta3"):
            value = getattr(self, name)
            if value != 0.0:
                raise ValueError(f"{name} = {value!r}: apidsmc-fixed has the adaptation off; "
                                 "valid value 0 (use 'apidsmc' for adaptive gains)")
        return self


class APIDSMCNoDO(APIDSMC):
    """APIDSMC without the disturbance observer (u_n = 0, eq. 43)."""

    observer: bool = Field(False, description="disturbance observer: off")

    @model_validator(mode="after")
    def _no_observer(self):
        if self.observer:
            raise ValueError("observer = True: apidsmc-no-do has the observer off; valid "
                             "value False (use 'apidsmc' for the observer)")
        return self
