"""Batches of closed-loop runs in one compiled, parallel kernel (numba ``prange``).

Each variant is a full closed-loop run without traces: only the in-kernel metrics
(:mod:`flexarm.sim._online_metrics`), the status and the final state are kept. By default
the variants run in lockstep blocks (:mod:`flexarm.sim._lockstep`, the plant's sub-steps
vectorised over a block); ``kernel="reference"`` runs each as the single-run loop
(:func:`flexarm.sim._loop.closed_loop`) — the same numbers, bit for bit. Blocks or
variants are spread over the cores; a diverged or failed variant is an outcome recorded
in its row, never an exception.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

import numpy as np

from .._jit import call_compiled, compiled_or_cached
from ..errors import ParameterError
from ..params import InitialState, SensorParams, SimSettings
from ..plant.model import initial_state, model_named, model_of, plant_vector
from ._codegen import lockstep_module, loop_module, step_reference
from .engine import horizon_of, metric_configs, sensor_vectors, substep_counts
from ._kernel import I_STATUS, I_TICK, NINFO
from ._online_metrics import METRIC_NAMES, NMA, metrics_from_accumulators  # noqa: F401
from .records import BatchArrays, BatchOutputs
from .status import LABELS

@dataclass(frozen=True)
class BatchResult:
    """Per-variant metrics (dict of arrays, :data:`METRIC_NAMES`), status and failure time."""

    metrics: dict[str, np.ndarray]
    status: np.ndarray
    failure_time: np.ndarray
    final_state: np.ndarray

    def __len__(self) -> int:
        return len(self.status)

    def row(self, i: int) -> dict:
        out = {k: v[i].item() for k, v in self.metrics.items()}
        out["status"] = str(self.status[i])
        return out

    def to_pandas(self):
        import pandas as pd

        df = pd.DataFrame(self.metrics)
        df["status"] = self.status
        df["failure_time_s"] = self.failure_time
        return df


def simulate_batch(plants, controllers, settings: SimSettings | None = None, *,
                   initials=None, sensors=None, metric_windows=(3.0, 4.5),
                   parallel: bool = True, threads: int | None = None,
                   kernel: str = "auto", lanes: int | None = None,
                   vectors: np.ndarray | None = None,
                   substeps: np.ndarray | None = None) -> BatchResult:
    """Run many variants (lists of equal length, or one controller for all) in parallel.

    All controllers must be compiled controllers with one step function (their vectors may differ:
    e.g. each with its own nominal model). Returns per-variant metrics and status.

    ``parallel=False`` runs the variants one after another on the calling thread with
    the GIL released (for callers that parallelise themselves, e.g. Dask worker
    threads); ``threads`` caps numba's threads for a parallel batch (default: all).
    Either way every variant's numbers are the same, bit for bit.

    ``kernel``: ``"auto"`` (the default) picks one of the two below by
    :func:`choose_kernel`; ``"lockstep"`` runs the variants in blocks of ``lanes``
    (1 ≤ lanes ≤ :data:`flexarm.sim._lockstep.LANES`, default that) with the plant's
    sub-steps vectorised over the block (:mod:`flexarm.sim._lockstep`); ``"reference"``
    one variant after another (:func:`flexarm.sim._loop.closed_loop_batch`, the single-run
    kernel per variant). Both give the same numbers, bit for bit
    (tests/sim/test_lockstep.py).

    ``vectors``, ``substeps``: the plant vectors and sub-step counts, when the caller has
    computed them already (:func:`prepare_batch`).
    """
    args = prepare_batch(plants, controllers, settings, initials=initials, sensors=sensors,
                         metric_windows=metric_windows, vectors=vectors, substeps=substeps)
    if kernel == "auto":
        plant0 = plants[0] if isinstance(plants, (list, tuple)) else plants
        ctrl0 = controllers[0] if isinstance(controllers, (list, tuple)) else controllers
        kernel = choose_kernel(len(args),
                               (settings or SimSettings()).duration, plant0, ctrl0)
    return run_prepared(args, parallel=parallel, threads=threads, kernel=kernel, lanes=lanes)


@dataclass(frozen=True)
class PreparedBatch:
    """The flat kernel arrays of a batch (see :func:`prepare_batch`)."""

    arrays: BatchArrays
    T: float
    #: which compiled loop runs it: (link-model name, state size, step module, step name) —
    #: names, not modules, so a prepared batch pickles (Dask)
    kernel_key: tuple = ()

    def kernel(self):
        """The loop instance (:mod:`flexarm.sim._loop`) of the batch's model and controller."""
        model, nx, module, name = self.kernel_key
        step = getattr(importlib.import_module(module), name)
        return loop_module(model_named(model), nx, step)

    def lockstep_kernel(self):
        """The lockstep instance (:mod:`flexarm.sim._lockstep`) of the batch's model and
        controller."""
        model, nx, module, name = self.kernel_key
        step = getattr(importlib.import_module(module), name)
        return lockstep_module(model_named(model), nx, step, self.lane_sizes)

    @property
    def lane_sizes(self) -> tuple[int, int, int, int]:
        """(plant vector, controller parameters, controller state, internals) lengths: the
        lockstep instance's block layout (:func:`flexarm.sim._codegen.lockstep_module`)."""
        a = self.arrays
        return (a.P.shape[1], a.CP.shape[1], a.CS0.shape[1], int(a.n_int))

    def __len__(self) -> int:
        return self.arrays.P.shape[0]


KERNELS = ("lockstep", "reference")

#: simulated time (variants × duration, in s) from which a batch compiles the lockstep
#: kernel when it is not cached yet. Measured on 2 cores (docs/compiling.md): the lockstep
#: kernel costs ≈ 45 s more to compile than the per-variant kernel (which is the single
#: run's loop, already compiled by a first run) and runs ≈ 880 paper runs (10 s each) per
#: second against ≈ 180, saving ≈ 4.4 ms a run: a cold compile repays itself from ≈ 10 000
#: runs of 10 s, 10⁵ s of simulated time. Once cached, the lockstep kernel runs every
#: batch of more than one variant.
LOCKSTEP_MIN_SIM_SECONDS = 1.0e5


def choose_kernel(n_variants: int, duration: float, plant, controller) -> str:
    """``"lockstep"`` or ``"reference"`` for a batch of ``n_variants`` runs of ``duration``
    seconds of this plant and controller: the lockstep kernel when it is compiled already
    (in this process or in the disk cache) and the batch has more than one variant, or when
    the batch is large enough to repay its compilation (:data:`LOCKSTEP_MIN_SIM_SECONDS`);
    the per-variant kernel otherwise. Both give the same numbers, bit for bit."""
    if n_variants * duration >= LOCKSTEP_MIN_SIM_SECONDS:
        return "lockstep"
    if n_variants <= 1:
        return "reference"
    try:
        return "lockstep" if compiled_or_cached(lockstep_entry(plant, controller)) \
            else "reference"
    except Exception:  # pragma: no cover - cannot tell: the kernel that compiles fastest
        return "reference"


def lockstep_entry(plant, controller):
    """The numba dispatcher of the lockstep kernel that runs batches of ``plant`` +
    ``controller`` (its own instance per block layout, :attr:`PreparedBatch.lane_sizes`)."""
    return prepare_batch([plant], controller, SimSettings()).lockstep_kernel().lockstep_batch


def run_prepared(batch: PreparedBatch, *, parallel: bool = True,
                 threads: int | None = None, kernel: str = "lockstep",
                 lanes: int | None = None) -> BatchResult:
    """Run a :class:`PreparedBatch` in the compiled kernel; the arrays are not modified.

    ``kernel`` and ``lanes``: see :func:`simulate_batch`."""
    import numba

    P, X0, T, MC = batch.arrays.P, batch.arrays.X0, batch.arrays.T, batch.arrays.MC
    if kernel == "auto":
        raise ParameterError("run_prepared: kernel = 'auto' is simulate_batch's; give "
                             "'lockstep' or 'reference'")
    if kernel not in KERNELS:
        raise ParameterError(f"simulate_batch: kernel = {kernel!r}; valid: 'auto', "
                             f"{', '.join(map(repr, KERNELS))}")
    if kernel == "lockstep":
        lock = batch.lockstep_kernel()
        lanes = lock.LANES if lanes is None else lanes
        if not (isinstance(lanes, int) and 1 <= lanes <= lock.LANES):
            raise ParameterError(f"simulate_batch: lanes = {lanes!r}; valid: an integer, "
                                 f"1 ≤ lanes ≤ {lock.LANES}")
        entry = lock.lockstep_batch if parallel else lock.lockstep_batch_serial
        extra = (lanes,)
    else:
        ref = batch.kernel()
        entry = ref.closed_loop_batch if parallel else ref.closed_loop_batch_serial
        extra = ()
    nvar = P.shape[0]
    MA = np.zeros((nvar, NMA))
    INFO = np.zeros((nvar, NINFO), dtype=np.int64)
    XEND = np.zeros_like(X0)
    if parallel:
        if threads is not None:
            if not 1 <= threads:
                raise ParameterError(f"simulate_batch: threads = {threads!r}; valid range "
                                     f"1 ≤ threads ≤ {numba.config.NUMBA_NUM_THREADS}")
            before = numba.get_num_threads()
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    # the blocks (variants) go to numba's threads one at a time as each is free, not in
    # equal shares fixed up front: a thread slowed by another process, or given the
    # variants that run longest, does not hold the rest up
    # (each block writes only its own rows: the numbers do not depend on who ran it)
    chunk_before = numba.set_parallel_chunksize(1) if parallel else None
    try:
        call_compiled(entry, batch.arrays, BatchOutputs(MA, INFO, XEND), *extra)
    finally:
        if parallel:
            numba.set_parallel_chunksize(chunk_before)
        if parallel and threads is not None:
            numba.set_num_threads(before)
    metrics = metrics_from_accumulators(MA, MC, T)
    status = np.array(LABELS)[INFO[:, I_STATUS]]
    failure = np.where(INFO[:, I_STATUS] != 0, INFO[:, I_TICK] * T, np.nan)
    return BatchResult(metrics=metrics, status=status, failure_time=failure, final_state=XEND)


def prepare_batch(plants, controllers, settings: SimSettings | None = None, *,
                  initials=None, sensors=None, metric_windows=(3.0, 4.5),
                  vectors: np.ndarray | None = None,
                  substeps: np.ndarray | None = None) -> PreparedBatch:
    """The kernel arrays of a batch: the Python-side half of :func:`simulate_batch`.

    ``vectors`` and ``substeps``: the plants' vectors (:func:`~flexarm.plant.model.plant_vector`
    of each) and sub-step counts (:func:`~flexarm.sim.engine.substep_counts`) when the caller
    has them already (a study checks every variant's sub-steps before it batches them)."""
    settings = settings if settings is not None else SimSettings()
    plants = list(plants)
    nvar = len(plants)
    if nvar == 0:
        raise ParameterError("simulate_batch: plants is empty")
    if not isinstance(controllers, (list, tuple)):
        controllers = [controllers] * nvar
    if len(controllers) != nvar:
        raise ParameterError(f"simulate_batch: {len(controllers)} controllers for {nvar} plants")
    steps = {type(c).step_function for c in controllers}
    if len(steps) != 1:
        raise ParameterError("simulate_batch: controllers must share one compiled step "
                             f"function, got {sorted(type(c).__name__ for c in controllers)}")
    initials = list(initials) if initials is not None else [InitialState()] * nvar
    sensors = list(sensors) if sensors is not None else [SensorParams()] * nvar
    n = settings.n_ticks
    T = settings.sample_time
    names = tuple(controllers[0].internal_names)
    if vectors is None:
        vectors = [plant_vector(pl) for pl in plants]
    elif len(vectors) != nvar:
        raise ParameterError(f"simulate_batch: {len(vectors)} plant vectors for {nvar} plants")
    sizes = {v.shape[0] for v in vectors}
    if len(sizes) != 1:
        kinds = sorted({(pl.link_model, pl.beam.n_modes if pl.link_model == "beam" else 0)
                        for pl in plants})
        raise ParameterError(
            "simulate_batch: all plants of one batch must share the link model (and, for the "
            f"beam, n_modes and n_elements); got (link_model, n_modes) = {kinds}: run one "
            "batch per group")
    P = np.stack(vectors)
    X0 = np.stack([initial_state(P[i], ini) for i, ini in enumerate(initials)])
    CP = _controller_rows("parameter_vector", controllers, plants, settings)
    CS0 = _controller_rows("initial_state", controllers, plants, settings)
    if substeps is None:  # every variant's rate in one call; the first too stiff refused
        NSUB, errors = substep_counts(P, settings)
        bad = next((e for e in errors if e), None)
        if bad is not None:
            raise ParameterError(bad)
    else:
        NSUB = np.asarray(substeps, dtype=np.int64)
        if NSUB.shape != (nvar,) or not np.all(NSUB >= 1):
            raise ParameterError(f"simulate_batch: substeps must be {nvar} counts ≥ 1")
    by_sensors: dict[int, tuple] = {}  # a study's variants share their sensors object
    sv = [by_sensors.get(id(s)) or by_sensors.setdefault(id(s), sensor_vectors(s, n))
          for s in sensors]
    SP = np.stack([a for a, _ in sv])
    width = max(len(b) for _, b in sv)
    NOISE = np.zeros((nvar, width))
    for i, (_, b) in enumerate(sv):
        NOISE[i, : len(b)] = b
    MC = metric_configs(plants, P, controllers, names, settings, metric_windows)
    step = next(iter(steps))
    kernel_key = (model_of(P[0]).NAME, int(X0.shape[1]), *step_reference(step))
    arrays = BatchArrays(P, X0, CP, CS0, NSUB, SP, NOISE, MC, max(1, len(names)),
                         *horizon_of(settings))
    return PreparedBatch(arrays=arrays, T=float(T), kernel_key=kernel_key)


class _PlantRead(Exception):
    """Raised by :class:`_NoPlant` when a controller's vector reads its plant argument."""


class _NoPlant:
    """A stand-in plant that refuses every read: a controller's ``parameter_vector`` or
    ``initial_state`` that returns with it does not depend on the plant it is given."""

    __slots__ = ()

    def __getattribute__(self, name):
        raise _PlantRead(name)

    def __eq__(self, other):
        raise _PlantRead("==")

    def __hash__(self):
        raise _PlantRead("hash")

    def __bool__(self):
        raise _PlantRead("bool")

    def __len__(self):
        raise _PlantRead("len")

    def __iter__(self):
        raise _PlantRead("iter")


def _controller_rows(method: str, controllers, plants, settings) -> np.ndarray:
    """``controller.<method>(plant, settings)`` of every row, as float rows. A study's
    variants share one controller object across many true plants: a controller whose
    vector does not read the plant (called with :class:`_NoPlant`, it returns) gives
    one vector for all its rows, computed once; any other is called row by row."""
    shared: dict[int, np.ndarray | None] = {}
    rows = []
    for c, pl in zip(controllers, plants, strict=True):
        key = id(c)
        if key not in shared:
            try:
                shared[key] = np.asarray(getattr(c, method)(_NoPlant(), settings), float)
            except Exception:  # it reads the plant (or fails): row by row, as before
                shared[key] = None
        v = shared[key]
        rows.append(v if v is not None else np.asarray(getattr(c, method)(pl, settings), float))
    return np.stack(rows)
