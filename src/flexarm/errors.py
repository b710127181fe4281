"""Exceptions raised by flexarm.

Every error says what was wrong, the offending value and the valid range, so
a user can fix the input without reading the source.
"""

from __future__ import annotations


class FlexarmError(Exception):
    """Base class of all flexarm errors."""


class ParameterError(FlexarmError, ValueError):
    """A parameter (or scenario field) is missing, unknown, of the wrong type or out of range."""


class SimulationError(FlexarmError, RuntimeError):
    """A simulation diverged or failed; ``result`` holds the partial run."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result
