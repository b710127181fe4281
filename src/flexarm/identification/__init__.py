"""Identify the arm: fit the plant's parameters to a real arm's logs (:mod:`.fit`), read
and check those logs (:mod:`.log`), design the experiments that record them
(:mod:`.excite`)."""

from __future__ import annotations

from .excite import Excitation, excite, measured_signals
from .fit import IdentifiabilityError, Identification, identify, write_identification
from .log import ExperimentLog, read_log, write_log

__all__ = ["Excitation", "ExperimentLog", "IdentifiabilityError", "Identification", "excite",
           "identify", "measured_signals", "read_log", "write_identification", "write_log"]
