"""Bounded cost, said before it is paid: a cap on automatic sub-steps, a memory pre-flight.

* **Sub-steps.** The automatic RK4 sub-step count keeps h·|fastest eigenvalue| below
  ``sim.step_stiffness``. A stiff model (link stiffness 1e12, λ → 1 or λ → 0) asks for
  millions to 10¹⁶ sub-steps per sample and a run that never ends. Above
  :data:`MAX_AUTO_SUBSTEPS` (the same bound as an explicit ``sim.substeps``) the run is
  refused with a :class:`~flexarm.errors.ParameterError` naming the count it would need and
  the parameter that made the model stiff: the one whose paper-preset value lowers the
  fastest rate the most.
* **Memory.** A run logs every ``sim.log_every``-th sample of every signal and controller
  internal (float64; the metrics still see every sample).
  :func:`check_log_memory` refuses, before anything is allocated, a run whose log would
  exceed :func:`memory_limit` (half the machine's memory; ``FLEXARM_MAX_LOG_BYTES``
  overrides it).
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..errors import ParameterError
from ..params import plant_preset
from ..plant import layout
from ..plant.model import fastest_rate, plant_vector, with_derived
from ._kernel import SIGNALS

__all__ = ["MAX_AUTO_SUBSTEPS", "check_log_memory", "check_substeps", "log_bytes",
           "memory_limit", "stiff_parameter"]

#: the largest automatic sub-step count (sim.substeps accepts at most this too)
MAX_AUTO_SUBSTEPS = 10_000

#: primary plant-vector slots a stiff model is blamed on, with their scenario keys
_SUSPECTS = (
    ("P_C", "plant.link.stiffness"),
    ("P_KE", "plant.environment.stiffness"),
    ("P_VE", "plant.environment.damping"),
    ("P_LAM", "plant.environment.contact_ratio"),
    ("P_M", "plant.link.tip_mass"),
    ("P_J", "plant.motor.inertia"),
    ("P_V", "plant.motor.viscous_friction"),
    ("P_TAU", "plant.link.kelvin_voigt"),
)


def _fastest(p: np.ndarray) -> float:

    return float(fastest_rate(p))


def stiff_parameter(p: np.ndarray) -> tuple[str, float, float] | None:
    """(scenario key, its value, the fastest rate with the preset's value) of the plant slot
    whose paper-preset value lowers the fastest rate the most; None if none does."""

    ref = plant_vector(plant_preset("paper"))
    base = _fastest(p)
    best = None
    for slot_name, key in _SUSPECTS:
        slot = getattr(layout, slot_name)
        if p[slot] == ref[slot]:
            continue
        q = np.array(p, dtype=float, copy=True)
        q[slot] = ref[slot]
        try:
            rate = _fastest(with_derived(q))
        except (ParameterError, ValueError, ZeroDivisionError, FloatingPointError):
            continue
        if math.isfinite(rate) and rate < base and (best is None or rate < best[2]):
            best = (key, float(p[slot]), rate)
    return best


def check_substeps(p: np.ndarray, settings, n: int) -> int:
    """The automatic count ``n``, or a ParameterError when it is above the cap."""
    if n <= MAX_AUTO_SUBSTEPS:
        return n
    rate = _fastest(p)
    blame = stiff_parameter(p)
    why = ""
    if blame is not None:
        key, value, relaxed = blame
        need = max(1, math.ceil(settings.sample_time * relaxed / settings.step_stiffness - 1e-9))
        why = (f"; the stiffness comes from {key} = {value:.6g} (at the paper's value the "
               f"run needs {need} sub-steps)")
    raise ParameterError(
        f"the model is too stiff for the automatic sub-steps: fastest eigenvalue "
        f"{rate:.3g} 1/s needs {float(n):.3g} RK4 sub-steps per sample of "
        f"sim.sample_time = {settings.sample_time:g} s (sim.step_stiffness = "
        f"{settings.step_stiffness:g}), more than the cap {MAX_AUTO_SUBSTEPS}{why}; "
        "change that parameter, or shorten sim.sample_time")


# --------------------------------------------------------------------------- memory
def memory_limit() -> int:
    """Bytes a run's log may take: ``FLEXARM_MAX_LOG_BYTES``, else half the machine's memory."""
    env = os.environ.get("FLEXARM_MAX_LOG_BYTES")
    if env:
        try:
            return int(float(env))
        except ValueError:
            raise ParameterError(f"FLEXARM_MAX_LOG_BYTES = {env!r}: expected a number of "
                                 "bytes") from None
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2)
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def log_bytes(settings, controller=None) -> int:
    """Bytes of the float64 log of a run: logged samples (every ``sim.log_every``-th) ×
    (signals + controller internals)."""
    columns = len(SIGNALS) + len(getattr(controller, "internal_names", ()) or ())
    return int(settings.n_logged) * columns * 8


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def _every_needed(settings, need: int, limit: int) -> int:
    """The smallest ``sim.log_every`` whose log fits in ``limit`` bytes (``need`` at the
    current stride)."""
    per_sample = need / settings.n_logged
    fits = max(2, int(limit // per_sample))  # samples that fit: 0 and at least one more
    return max(settings.log_every + 1, math.ceil(settings.n_ticks / (fits - 1)))


def check_log_memory(settings, controller=None, *, runs: int = 1) -> int:
    """The log's size in bytes, or a ParameterError when it is above :func:`memory_limit`."""
    need = log_bytes(settings, controller) * runs
    limit = memory_limit()
    if need > limit:
        raise ParameterError(
            f"sim.duration = {settings.duration:g} s at sim.sample_time = "
            f"{settings.sample_time:g} s with sim.log_every = {settings.log_every} logs "
            f"{settings.n_logged:.4g} samples"
            + (f" × {runs} runs" if runs > 1 else "")
            + f": {_gib(need)}, more than the memory limit {_gib(limit)} (half this machine's "
            "memory; FLEXARM_MAX_LOG_BYTES sets it); raise sim.log_every (keep every k-th "
            f"sample; ≥ {_every_needed(settings, need, limit)} here), shorten sim.duration "
            "or lengthen sim.sample_time")
    return need
