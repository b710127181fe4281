"""A cold single-run kernel compiled on two cores: a helper process compiles the plant's part.

numba compiles in one thread, under a lock. A first run's kernel (the closed loop of a
link model and a controller, docs/compiling.md) calls two trees of functions that share
little: the controller's step, and the plant's side of a sample (:mod:`flexarm.sim._sample`:
sensing, the hold, the metrics and the located-event advance). When the kernel is not
cached, :func:`start` launches ``python -m flexarm.sim.compile_ahead`` on the machine's other
core. It compiles, into the shared disk cache, what the run calls besides the step, for
types that follow from the link model alone (:func:`plant_jobs`): the two halves of a
sample, the plant's rest Jacobians (the automatic sub-steps) and its initial mode, and the
metrics' Python twin. Meanwhile this process checks the run's inputs and compiles the
controller's step (:func:`compile_step`, the larger tree, in :meth:`Helper.finish`), then
waits for the helper; the loop's own compilation loads the rest from the cache.

Only time moves: the helper compiles for the very types the run calls those functions
with (``tests/sim/test_compile_ahead.py`` pins them), and whatever it did not compile (it
failed, it was slow, a type differs) this process compiles itself, as it would have
without it. It is not started with one core, or none idle (as many processes runnable
as cores: a helper would only compete with what runs), under ``NUMBA_DISABLE_JIT``, when
the plant's part is cached already, or when ``FLEXARM_COMPILE_AHEAD=0`` (``=1`` starts it
whatever the load).
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import time

import numba
import numpy as np
from numba import types

from .._jit import cache_lock, compile_shared, compiled_or_cached
from ..kernel.lanes import returned_type
from ..plant.layout import NY
from ._codegen import sample_module
from ._kernel import NLS, NSIG
from ._online_metrics import metrics_from_trace
from .records import Horizon, MetricTrace, PlantState, SampleContext

#: "0": compile every kernel in the calling process only; "1": start the helper whenever
#: there are two cores; unset (or "auto"): only when a core is idle
ENV_SWITCH = "FLEXARM_COMPILE_AHEAD"
#: the longest a run waits for the helper before compiling the rest itself [s]
WAIT_S = 120.0


def plant_jobs(model, nx: int) -> list[tuple[object, tuple]]:
    """(dispatcher, argument types) of what a run of link-model module ``model`` (``nx``
    state slots) compiles besides its controller's step and its loop: the two halves of a
    sample (:func:`flexarm.sim._codegen.sample_module`) as the loops call them, the rest
    Jacobians and the initial mode of its integrator, and the metrics' Python twin; the
    halves are left out when the model's hooks cannot be typed alone."""
    sample = sample_module(model, nx)
    plant, hooks = sample.plant, sample.model
    f8, i8 = types.float64, types.int64
    vec, ivec = f8[::1], i8[::1]
    jobs: list[tuple[object, tuple]] = [
        (plant.rest_jacobians, (f8[:, ::1], f8, f8[:, :, :, ::1])),
        (plant.initial_mode, (vec, vec, ivec)),
        (metrics_from_trace.python_twin,
         (vec, vec, f8, types.BaseTuple.from_types((vec,) * len(MetricTrace._fields),
                                                   MetricTrace), vec, ivec)),
    ]
    x = returned_type(plant.load, (vec,))
    c = returned_type(hooks.consts, (vec, f8))
    aux = None if x is None or c is None else returned_type(hooks.link, (x, i8, c))
    if aux is None:
        return jobs
    state = types.BaseTuple.from_types((x, i8, i8, c, aux), PlantState)
    v = np.zeros(1)
    ctx = numba.typeof(SampleContext(v, 1, v, v, np.zeros(NY), np.zeros(NY), np.zeros(NLS),
                                     np.zeros((NSIG, 1)), v, v, v, v,
                                     np.zeros(1, dtype=np.int64), v,
                                     np.zeros(2, dtype=np.int64)))
    horizon = numba.typeof(Horizon(1.0, 1, 1.0, 1))
    return [(sample.sample_measure, (i8, state, ctx, f8)),
            (sample.sample_hold, (i8, f8, state, horizon, ctx)), *jobs]


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        return os.cpu_count() or 1


def _runnable() -> int | None:
    """The processes runnable now, this one included (Linux's /proc/loadavg), or None."""
    try:
        with open("/proc/loadavg") as f:
            return int(f.read().split()[3].split("/")[0])
    except (OSError, ValueError, IndexError):
        return None


def _idle_core() -> bool:
    """Whether another core is idle now: fewer processes runnable than this process's
    cores; where that is not told, the last minute's load average at most the cores less
    one."""
    cores, running = _cores(), _runnable()
    if running is not None:
        return running < cores
    try:
        return os.getloadavg()[0] <= cores - 1
    except (AttributeError, OSError):
        return True


def _wanted(model, nx: int) -> bool:
    switch = os.environ.get(ENV_SWITCH, "auto")
    if switch == "0" or numba.config.DISABLE_JIT or _cores() < 2:
        return False
    if switch != "1" and not _idle_core():  # a busy machine: a helper would only compete
        return False
    sample = sample_module(model, nx)
    return not all(compiled_or_cached(d) for d in (sample.sample_measure, sample.sample_hold,
                                                   sample.plant.rest_jacobians))


class Helper:
    """The helper process :func:`start` launched (``process`` None when none was)."""

    def __init__(self, process: subprocess.Popen | None = None):
        self.process = process

    def finish(self, loop=None, timeout: float = WAIT_S) -> None:
        """Compile the controller's step of loop module ``loop`` here (:func:`compile_step`)
        while the helper runs, then wait for the helper, at most ``timeout`` seconds (then
        it is stopped, and what it had not cached is compiled here). Called once the run's
        inputs are checked, just before its kernel compiles: an input refused is refused
        before a compilation is paid for."""
        if self.process is None:
            return
        if loop is not None:
            compile_step(loop)
        try:
            self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.stop()

    def stop(self) -> None:
        """Stop the helper if it still runs (its compile is not needed any more: cache
        writes are whole or nothing), and reap it."""
        if self.process is None:
            return
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()
        self.process = None

    def __del__(self):  # a run that raised before its kernel: no process left behind
        try:
            self.stop()
        except Exception:  # interpreter shutdown: the process ends with its parent's pipes
            pass


def start(model, nx: int) -> Helper:
    """Start compiling the plant's part (:func:`plant_jobs`) of link-model module ``model``
    (``nx`` state slots) in a helper process, unless it is cached or the helper is not
    wanted (see the module's docstring), or the model's module cannot be imported by name
    (defined in a script's ``__main__``)."""
    if model.__name__ == "__main__" or not _wanted(model, nx):
        return Helper()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    try:
        return Helper(subprocess.Popen(
            [sys.executable, "-m", __name__, model.__name__, str(nx)], env=env,
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    except OSError:  # no process to spare: compile here
        return Helper()


def compile_step(loop) -> None:
    """Compile the controller's step of loop module ``loop`` for the types its closed loop
    calls it with (the controller's vectors are float64 arrays, as the engine makes them),
    while the helper compiles the plant's part; a step that does not compile alone is left
    to the loop's own compilation, which reports what is wrong with it."""
    step = getattr(loop, "controller_step", None)
    if not hasattr(step, "compile"):
        return
    vec = types.float64[::1]
    try:
        compile_shared(step, (types.int64, types.float64, vec, vec, vec, vec))
    except Exception:  # the loop's compilation raises it, with its context
        return


def _main(model_name: str, nx: str) -> int:
    t0 = time.perf_counter()
    model = importlib.import_module(model_name)
    jobs = plant_jobs(model, int(nx))
    # one helper compiles them: processes starting together on a cold cache each start one
    with cache_lock(f"{model_name}-{nx}.ahead"):
        done = 0
        for dispatcher, sig in jobs:
            try:
                dispatcher.compile(sig)
                done += 1
            except Exception as exc:  # left to the run, which reports it with its context
                print(f"{dispatcher.py_func.__qualname__}: {exc}", file=sys.stderr)
    print(f"compiled {done} functions of {model_name} in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr)
    return 0 if done == len(jobs) else 1


if __name__ == "__main__":
    sys.exit(_main(*sys.argv[1:]))
