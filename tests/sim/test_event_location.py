"""Event location edge cases of sim/integrate.py (regression tests named after the bug)."""

from __future__ import annotations

from flexarm.control.apidsmc import APIDSMC
from flexarm.params import SimSettings, plant_preset
from flexarm.sim.engine import simulate


def test_stop_starting_on_the_switching_surface_is_located_not_repeated():
    """Bug: after a stop event the motor rate is exactly 0 (g = 0 at the step start). If the
    motor then slipped forward and came back to rest within the same RK4 step, the event
    was "already past zero" and applied at once, again and again at the same instant: a
    Zeno loop that failed the run ("more than 64 mode switches within one sample") at
    t = 9.539 s. Found with the beam plant at tip contact and λ̂ ≤ 0.97. The crossing inside
    the step is now located (the run completes with 14 events)."""
    plant = plant_preset("paper", contact_ratio=1.0, link_model="beam")
    ctrl = APIDSMC(nominal=plant_preset("paper", contact_ratio=0.8), contact_ratio_max=0.97)
    r = simulate(plant, ctrl, SimSettings(duration=10.0))
    assert r.status == "completed", r.message
    times = [e.time for e in r.events if e.kind == "stop"]
    assert len(times) == len(set(times))  # no event repeated at one instant
