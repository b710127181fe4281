"""Running a scenario: its plant, controller and settings through :func:`simulate`, with
the initial state, sensors and metric windows it sets.

A scenario (:class:`flexarm.io.schema.Scenario`) is read here only by its fields
(``plant``, ``controller``, ``sim``, ``initial``, ``sensors``, ``metrics``), so the layers
below the scenario files (analysis) can run one without importing them.
"""

from __future__ import annotations

from .cost import check_log_memory
from .engine import simulate


def build(s):
    """(plant, controller, settings) for :func:`flexarm.sim.engine.simulate`."""
    return s.plant, s.controller, s.sim


def run_options(s) -> dict:
    """The keyword arguments of :func:`~flexarm.sim.engine.simulate` (and, each as a
    one-element list, of :func:`~flexarm.sim.batch.simulate_batch`) a scenario sets beyond
    (plant, controller, settings): its initial state, its sensors, its metric windows."""
    return {"initial": s.initial, "sensors": s.sensors,
            "metric_windows": (s.metrics.t_c, s.metrics.t_p)}


def run_scenario(s, *, method: str = "compiled", raise_on_failure: bool = False):
    """Simulate a scenario; returns the :class:`~flexarm.sim.result.SimulationResult`."""
    plant, controller, settings = build(s)
    check_log_memory(settings, controller)  # before anything is allocated
    return simulate(plant, controller, settings, method=method, raise_on_failure=raise_on_failure,
                    **run_options(s))
