"""What a controller is, for the engine.

* A **compiled controller** (:class:`CompiledController`) names a kind in
  :mod:`flexarm.control.compiled` and supplies its parameter and initial-state
  vectors; it runs inside the compiled kernel, and its ``stepper`` runs the very
  same compiled step from Python (for the checking path).
* A **Python controller** is any object with ``step(k, t, y) -> u`` (sample
  index, time t_k = k·T [s], measurement vector y of true plant signals laid out
  as ``flexarm.plant.layout.Y_*``, returning the commanded voltage [V]), an
  optional ``reset()`` called before a run and an optional ``internal_names``
  tuple with ``internals`` (a sequence of floats) describing logged internals.
  It runs in a slower Python loop around the same compiled plant.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class PythonController(Protocol):
    def step(self, k: int, t: float, y: np.ndarray) -> float: ...


class CompiledController:
    """Mixin for controllers with a compiled step; subclasses define the three hooks."""

    kind: int
    internal_names: tuple[str, ...] = ()

    def parameter_vector(self, plant, settings) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def initial_state(self, plant, settings) -> np.ndarray:
        return np.zeros(1)

    def stepper(self, plant, settings) -> CompiledStepper:
        return CompiledStepper(self, plant, settings)


class CompiledStepper:
    """Runs a compiled controller's step from Python, one sample at a time."""

    def __init__(self, controller: CompiledController, plant, settings):
        self.controller = controller
        self.kind = controller.kind
        self.cp = np.ascontiguousarray(controller.parameter_vector(plant, settings), dtype=float)
        self._cs0 = np.ascontiguousarray(controller.initial_state(plant, settings), dtype=float)
        self.internal_names = controller.internal_names
        self.internals = np.zeros(max(1, len(self.internal_names)))
        self.reset()

    def reset(self) -> None:
        self.cs = self._cs0.copy()

    def step(self, k: int, t: float, y: np.ndarray) -> float:
        from .compiled import controller_step

        return controller_step(self.kind, k, t, y, self.cp, self.cs, self.internals)
