"""Suite-wide set-up: the first compilation of the kernels most tests share, split over the
pytest-xdist workers before they take tests.

Compilation is much of the suite's time (a kernel takes 10 to 70 s on a cold cache, the
suite's tests run in seconds once it is cached; docs/compiling.md). Left to the test order,
both workers would start with tests that need the same few kernels and wait on each
other's compilation (the compile lock, :func:`flexarm._jit.call_compiled`) while the other
kernels wait. Here each worker first compiles its share of them (largest first, each to
the worker with least so far, by their measured compile times), so the two compile side
by side. Without xdist (``-n 0``) nothing is done ahead: each kernel compiles on first
use, as for a user.
"""

from __future__ import annotations

import math
import os


def _paper08(batch: bool):
    from flexarm.io.scenario import load_scenario
    from flexarm.sim.compile_cache import compile_kernel

    s = load_scenario("paper-08")
    compile_kernel(s.plant, s.controller, s.sim, batch=batch)


def _pd(link_model: str | None, batch: bool = False):
    from flexarm.control.pd import PDController
    from flexarm.control.trajectory import RampTrajectory
    from flexarm.params import SimSettings, plant_preset
    from flexarm.sim.compile_cache import compile_kernel

    pd = PDController(kp=200.0, kd=20.0,
                      trajectory=RampTrajectory(end=math.radians(30.0), t_end=0.6))
    kw = {} if link_model is None else {"link_model": link_model}
    compile_kernel(plant_preset("paper", contact_ratio=0.8, **kw), pd, SimSettings(),
                   batch=batch)


#: (seconds to compile, measured on the 2-core CI machine; what compiles it)
SHARED_KERNELS = (
    (68, lambda: _paper08(batch=True)),  # the lockstep tests', and large batches'
    (44, lambda: _pd("beam", batch=True)),
    (18, lambda: _paper08(batch=False)),  # every single paper-08 run, small batches
    (21, lambda: _pd("beam")),
    (14, lambda: _pd(None)),
)


def _share(worker: int, workers: int):
    """This worker's share of :data:`SHARED_KERNELS` (longest first to the least loaded)."""
    load = [0.0] * workers
    mine = []
    for cost, job in sorted(SHARED_KERNELS, key=lambda kj: -kj[0]):
        w = load.index(min(load))
        load[w] += cost
        if w == worker:
            mine.append(job)
    return mine


def pytest_sessionstart(session):
    worker = os.environ.get("PYTEST_XDIST_WORKER")  # gw0, gw1, … (unset without xdist)
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if worker is None or workers < 2:
        return
    for job in _share(int(worker.removeprefix("gw")), workers):
        job()
