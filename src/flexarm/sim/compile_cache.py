"""Whether the compiled kernel a run needs is in numba's disk cache, and compiling it ahead.

The first run of a (link model, controller) pair compiles its kernel — seconds that look
like a hang (docs/compiling.md). :func:`kernel_cached` answers cheaply whether that is
about to happen:
numba writes an index file (``<module>.<function>-<line>.py<ver>.nbi``) beside each cached
function, under flexarm's cache directory for the current sources
(:mod:`flexarm._jit`), so the kernel is cached when the index of its entry function
exists. :func:`compile_kernel` compiles it with a one-sample run of the same plant and
controller (the same argument types, so the same machine code as the real run), for a
caller that wants to time it (the CLI's "compiling …" line).
"""

from __future__ import annotations

from .._jit import compiled_or_cached
from ..params import InitialState
from ..plant.model import initial_state, model_of, plant_vector
from ._codegen import loop_module
from .batch import lockstep_entry, simulate_batch
from .engine import simulate


def _kernel_entry(plant, controller, *, batch: bool | str):
    """The numba dispatcher a run (or a batch) of ``plant`` + ``controller`` calls."""
    if batch is True or batch == "lockstep":
        return lockstep_entry(plant, controller)
    p = plant_vector(plant)
    nx = initial_state(p, InitialState()).shape[0]
    step = type(controller).step_function
    loop = loop_module(model_of(p), nx, step)
    return loop.closed_loop_batch if batch == "reference" else loop.closed_loop


def kernel_cached(plant, controller, *, batch: bool | str = False,
                  unknown: bool = True) -> bool:
    """True when the kernel of this pair is in the disk cache, False when the next run
    compiles it; ``unknown`` when it cannot be told (a Python controller, …: by default
    True, so that no compilation is announced). ``batch``: False the single-run kernel,
    True or ``"lockstep"`` the lockstep batch kernel, ``"reference"`` the per-variant
    batch kernel."""
    try:
        return compiled_or_cached(_kernel_entry(plant, controller, batch=batch))
    except Exception:
        return unknown


def compile_kernel(plant, controller, settings, *, batch: bool | str = False) -> None:
    """Compile (or load) the kernel with a one-sample run of ``plant`` + ``controller``
    (``batch`` as :func:`kernel_cached`'s)."""
    one = settings.model_copy(update={"duration": settings.sample_time, "log_every": 1})
    if batch:
        simulate_batch([plant], controller, one,
                       kernel="reference" if batch == "reference" else "lockstep")
    else:
        simulate(plant, controller, one)
