"""What a controller is, for the engine: the open controller protocol.

* A **compiled controller** (:class:`CompiledController`) names its compiled step function
  ``step(k, t, y, cp, cs, out) -> u`` (a numba ``@njit`` function defined at the top level
  of an importable module: sample index k, time t = k·T [s], measurement vector y laid out
  as ``flexarm.plant.layout.Y_*``, its parameter vector cp, its state vector cs (updated in
  place), a row ``out`` for its logged internals; it returns the commanded voltage before
  saturation) and supplies its parameter and initial-state vectors. The kernel is
  specialised for that step at compile time (:mod:`flexarm.sim._codegen`): no registry of
  kinds, no package file to edit. Internals are declared with names and units.
* A **Python controller** is any object with ``step(k, t, m) -> u``, an optional
  ``reset()`` called before a run and an optional ``internal_names`` tuple with
  ``internals`` (a sequence of floats) describing logged internals. It declares what it
  measures by name (``measurements = ("motor_angle", "motor_rate")``, names and units in
  ``flexarm.plant.layout.MEASUREMENTS``) and then receives ``m`` as a dict of those; one
  that declares nothing receives the whole vector y as an array. It runs in a slower
  Python loop around the same compiled plant (:class:`PythonStepper`).

A compiled controller in a user's own package is found by name through the entry-point
group ``flexarm.controllers`` (:func:`flexarm.control.registry.controller_class`).
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..errors import ParameterError
from ..plant.layout import MEASUREMENTS


@runtime_checkable
class PythonController(Protocol):
    def step(self, k: int, t: float, y: np.ndarray) -> float: ...


class Internal(NamedTuple):
    """A logged internal signal of a controller."""

    name: str
    unit: str
    long_name: str = ""


class LaneForm(NamedTuple):
    """The optional lane form of a compiled step, for the lockstep batch
    (:mod:`flexarm.sim._lockstep`): the step as two halves around the advance of an inner
    link model (Block III's fictitious arm), which the batch then takes for all its lanes
    together with the same sub-step machinery as the plant's.

    A step module declares it as ``<step name>_lanes = LaneForm(...)`` next to the step
    (found by :func:`lane_form`); it must compute what the step computes, bit for bit, and
    is best written, as :mod:`flexarm.control.apidsmc` does, from the very pieces the step
    is composed of. A step without one runs whole, lane by lane.

    * ``advance``: the compiled advance of the inner link model,
      :func:`flexarm.plant.model.advance_of` (e.g. ``advance_of("lumped")``);
    * ``begin(k, t, y, cp, cs) -> (go, x, contact, slip, C, nsub, dt)``: the step up to the
      inner advance: the inner model's state tuple, mode and interval constants, to be
      advanced over [0, dt] in ``nsub`` RK4 sub-steps when ``go``;
    * ``events(cs) -> n_ev``: the inner advance's event counters (a view of cs);
    * ``end(k, t, y, cp, cs, out, x, contact, slip, C, failed) -> u``: the rest of the
      step from the advanced inner state (``failed``: more than ``max_events`` events).
    """

    advance: object
    begin: object
    events: object
    end: object
    max_events: int


def lane_form(step) -> LaneForm | None:
    """The :class:`LaneForm` the module of compiled step ``step`` declares for it, or None."""
    import sys

    py_func = getattr(step, "py_func", step)
    form = getattr(sys.modules.get(py_func.__module__), f"{py_func.__name__}_lanes", None)
    return form if isinstance(form, LaneForm) else None


class CompiledController:
    """Mixin for controllers with a compiled step.

    Subclasses set ``step_function`` (the compiled step), ``internals`` (declared
    :class:`Internal` signals, in the order the step writes them to ``out``) and define
    :meth:`parameter_vector` (and :meth:`initial_state` when the step keeps state).
    """

    step_function: ClassVar = None
    internals: ClassVar[tuple[Internal, ...]] = ()

    @property
    def internal_names(self) -> tuple[str, ...]:
        return tuple(i.name for i in self.internals)

    @classmethod
    def for_plant(cls, plant, **params):
        """The controller designed for ``plant`` (the scenario's design plant: the
        controller's model) with ``params`` overriding its defaults. Controllers with a
        model of the plant (e.g. :class:`~flexarm.control.apidsmc.APIDSMC`) take it from
        here; the default ignores the plant."""
        return cls(**params)

    @classmethod
    def design_model(cls, design: dict, given: dict) -> dict:
        """The controller's model of the plant (its ``nominal``, as a plain table) from the
        scenario's design plant ``design`` (the plant with ``[nominal]`` merged over it);
        ``given`` is what ``[nominal]`` itself set. The default is the design plant; a
        controller whose model is narrower maps the plant onto it here
        (:meth:`flexarm.control.apidsmc.APIDSMC.design_model`)."""
        return design

    @classmethod
    def preset_defaults(cls, preset: str) -> dict:
        """Defaults that follow a scenario's parameter preset (``paper``, ``table1_si``);
        a scenario file's ``[controller]`` table is merged over them."""
        return {}

    def parameter_vector(self, plant, settings) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def initial_state(self, plant, settings) -> np.ndarray:
        return np.zeros(1)

    def stepper(self, plant, settings) -> CompiledStepper:
        return CompiledStepper(self, plant, settings)


class PythonStepper:
    """A Python controller as the loop runs it: its declared measurements picked from y."""

    def __init__(self, controller):
        if not callable(getattr(controller, "step", None)):
            raise ParameterError(f"controller {type(controller).__name__} has no "
                                 "step(k, t, m) method")
        self.controller = controller
        index = {name: i for i, (name, _) in enumerate(MEASUREMENTS)}
        wanted = getattr(controller, "measurements", None)
        if wanted is None:
            self._pick = None
        else:
            bad = [n for n in wanted if n not in index]
            if bad:
                raise ParameterError(f"{type(controller).__name__}.measurements: {bad} are "
                                     f"not measurements; valid: {list(index)}")
            self._pick = tuple((n, index[n]) for n in wanted)
        self.internal_names = tuple(getattr(controller, "internal_names", ()))

    @property
    def internals(self):
        return self.controller.internals

    def reset(self) -> None:
        reset = getattr(self.controller, "reset", None)
        if callable(reset):
            reset()

    def step(self, k: int, t: float, y: np.ndarray) -> float:
        if self._pick is None:
            return self.controller.step(k, t, y)
        return self.controller.step(k, t, {n: float(y[i]) for n, i in self._pick})


class CompiledStepper:
    """Runs a compiled controller's step from Python, one sample at a time."""

    def __init__(self, controller: CompiledController, plant, settings):
        self.controller = controller
        self.step_function = type(controller).step_function
        self.cp = np.ascontiguousarray(controller.parameter_vector(plant, settings), dtype=float)
        self._cs0 = np.ascontiguousarray(controller.initial_state(plant, settings), dtype=float)
        self.internal_names = controller.internal_names
        self.internals = np.zeros(max(1, len(self.internal_names)))
        self.reset()

    def reset(self) -> None:
        self.cs = self._cs0.copy()

    def step(self, k: int, t: float, y: np.ndarray) -> float:
        return self.step_function(k, t, y, self.cp, self.cs, self.internals)
