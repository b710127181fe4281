"""What a study is: its variants (scenario overrides), its plan (chunks, traces, the
configuration that keys its directory) and its result; the files it keeps."""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


from .. import __version__
from ..errors import ParameterError
from ..io.design import controller_model
from .summary import STATUSES, summarize  # noqa: F401  (STATUSES re-exported)



#: the default work of one chunk, in simulated samples (runs × duration / T): about two
#: seconds of the lockstep kernel on 2 cores (≈ 9 000 paper runs of 10 s a second, a run's
#: cost is close to proportional to its samples), so that a chunk keeps the kernel busy,
#: its rows and part file cost little beside it, and a killed study loses seconds
CHUNK_SAMPLES = 16_000_000

#: bounds of the default chunk size: at least this many runs (a chunk fills the lockstep
#: kernel's blocks on every core) …
MIN_CHUNK_SIZE = 32

#: … and, when that allows it, at least this many chunks (progress moves, and a Dask
#: cluster's workers share them)
MIN_CHUNKS = 8

MAX_CHUNK_SIZE = 100_000


def default_chunk_size(n_runs: int, n_samples: int) -> int:
    """Runs per chunk of a study of ``n_runs`` runs of ``n_samples`` samples each:
    :data:`CHUNK_SAMPLES` of work, at most ``n_runs / MIN_CHUNKS`` (rounded up), at least
    :data:`MIN_CHUNK_SIZE`. A function of the plan alone (it keys the study's directory)."""
    by_work = math.ceil(CHUNK_SAMPLES / max(1, int(n_samples)))
    by_count = math.ceil(int(n_runs) / MIN_CHUNKS)
    return int(min(MAX_CHUNK_SIZE, max(MIN_CHUNK_SIZE, min(by_work, by_count))))


MANIFEST = "manifest.json"

TABLE = "runs.parquet"

SUMMARY = "summary.json"

#: signals kept in traces (SI, as in :data:`flexarm.sim._kernel.SIGNALS`), then internals
TRACE_SIGNALS = ("motor_angle", "tip_angle", "contact_angle", "contact_force",
                 "coupling_torque", "command_voltage", "applied_voltage", "contact")

TRACE_INTERNALS = ("theta_d", "sigma", "lambda_hat", "K_P", "K_I", "K_D")


@dataclass(frozen=True)
class Variant:
    """One run of a study: overrides of the base scenario and what to record about it.

    ``params`` are the table's parameter columns (key path → value, the value actually
    set); ``seed``/``sample`` identify a Monte Carlo sample (root entropy and spawn key
    of :class:`numpy.random.SeedSequence`), ``None`` elsewhere.
    """

    overrides: tuple[str, ...]
    params: dict[str, Any] = field(default_factory=dict)
    seed: int | None = None
    sample: int | None = None
    label: str = ""

class LazyVariants(Sequence):
    """A study's variants made when asked for, from their index alone: ``make(k)`` is
    variant k (a Monte Carlo sample from its seed and k). A study of 10⁶ runs holds its
    chunk's variants, not all of them; ``fingerprint`` (what determines every variant,
    besides the base scenario) keys the plan instead of every variant's overrides."""

    def __init__(self, n: int, make, fingerprint: str):
        self._n = int(n)
        self._make = make
        self.fingerprint = fingerprint

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return tuple(self._make(k) for k in range(*i.indices(self._n)))
        k = int(i) + self._n if int(i) < 0 else int(i)
        if not 0 <= k < self._n:
            raise IndexError(f"variant {i} of {self._n}")
        return self._make(k)

    def __iter__(self):
        return (self._make(k) for k in range(self._n))

    def block(self, start: int, stop: int) -> Sequence:
        """Variants start … stop − 1 made together when ``make`` can (its ``block``, e.g. a
        Monte Carlo's draws as one array), else one by one: the same variants."""
        block = getattr(self._make, "block", None)
        return block(start, stop) if block is not None else self[start:stop]


@dataclass(frozen=True)
class StudyPlan:
    """A base scenario, its variants and how to cut them into chunks."""

    kind: str                     # "sweep", "mc" or "paper"
    name: str
    base: Any                     # flexarm.io.scenario.Scenario
    variants: tuple[Variant, ...] | LazyVariants
    config: dict = field(default_factory=dict)   # JSON-able description (in the manifest)
    chunk_size: int | None = None  # None: by work, default_chunk_size
    traces: bool = False

    def __post_init__(self):
        if not self.variants:
            raise ParameterError(f"study {self.name!r}: no runs (the study has 0 variants)")
        if self.chunk_size is None:  # with traces: runs one by one, traces held per chunk
            object.__setattr__(self, "chunk_size", MIN_CHUNK_SIZE if self.traces else
                               default_chunk_size(len(self.variants), self.base.sim.n_ticks + 1))
        if not (isinstance(self.chunk_size, int) and not isinstance(self.chunk_size, bool)
                and 1 <= self.chunk_size <= MAX_CHUNK_SIZE):
            raise ParameterError(f"chunk_size = {self.chunk_size!r}: valid range "
                                 f"1 ≤ chunk_size ≤ {MAX_CHUNK_SIZE}")

    @property
    def n_chunks(self) -> int:
        return math.ceil(len(self.variants) / self.chunk_size)

    def chunk(self, i: int) -> tuple[int, tuple[Variant, ...]]:
        """(index of the first run, variants) of chunk i."""
        start = self.chunk_start(i)
        return start, self.variants[start:start + self.chunk_size]

    def chunk_block(self, i: int) -> tuple[int, Sequence[Variant]]:
        """:meth:`chunk`, its variants made together where the plan can
        (:meth:`LazyVariants.block`): what a chunk runs."""
        start = self.chunk_start(i)
        if isinstance(self.variants, LazyVariants):
            return start, self.variants.block(start, start + self.chunk_runs(i))
        return self.chunk(i)

    def chunk_start(self, i: int) -> int:
        """The index of the first run of chunk i (its variants not made)."""
        return i * self.chunk_size

    def chunk_runs(self, i: int) -> int:
        """The number of runs of chunk i."""
        start = self.chunk_start(i)
        return min(self.chunk_size, len(self.variants) - start)

    def key(self) -> str:
        """Hash of everything that determines the results and the file layout."""
        from ..io.scenario import scenario_to_toml  # deferred: numba

        h = hashlib.sha256()
        head = {"kind": self.kind, "name": self.name, "chunk_size": self.chunk_size,
                "traces": self.traces, "n": len(self.variants), "flexarm": __version__,
                "config": self.config}
        h.update(json.dumps(head, sort_keys=True, default=str).encode())
        h.update(scenario_to_toml(self.base).encode())
        if isinstance(self.variants, LazyVariants):
            h.update(f"lazy {self.variants.fingerprint}".encode())
        else:
            for v in self.variants:
                h.update(json.dumps([v.overrides, v.seed, v.sample, v.label]).encode())
        return h.hexdigest()[:20]

@dataclass
class StudyResult:
    """The outcome of :func:`run_plan`: the table (one row per run) and, if asked, traces."""

    plan: StudyPlan
    table: Any                        # pandas.DataFrame, ordered by run
    traces: Any = None                # xarray.Dataset (run, time) or None
    directory: Path | None = None
    resumed_chunks: int = 0           # chunks found finished on disk
    computed_chunks: int = 0
    damaged_parts: tuple = ()         # parts found damaged and recomputed (name and why)

    def summary(self, **kw) -> dict:
        return {**summarize(self.table, **kw),
                "controller_model": controller_model(self.plan.base)}
