"""What a study is: its variants (scenario overrides), its plan (chunks, traces, the
configuration that keys its directory) and its result; the files it keeps."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


from ..errors import ParameterError
from ..sim.status import Status



DEFAULT_CHUNK_SIZE = 32

MANIFEST = "manifest.json"

TABLE = "runs.parquet"

SUMMARY = "summary.json"

#: signals kept in traces (SI, as in :data:`flexarm.sim._kernel.SIGNALS`), then internals
TRACE_SIGNALS = ("motor_angle", "tip_angle", "contact_angle", "contact_force",
                 "coupling_torque", "command_voltage", "applied_voltage", "contact")

TRACE_INTERNALS = ("theta_d", "sigma", "lambda_hat", "K_P", "K_I", "K_D")

STATUSES = tuple(s.value for s in Status)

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

@dataclass(frozen=True)
class StudyPlan:
    """A base scenario, its variants and how to cut them into chunks."""

    kind: str                     # "sweep", "mc" or "paper"
    name: str
    base: Any                     # flexarm.io.scenario.Scenario
    variants: tuple[Variant, ...]
    config: dict = field(default_factory=dict)   # JSON-able description (in the manifest)
    chunk_size: int = DEFAULT_CHUNK_SIZE
    traces: bool = False

    def __post_init__(self):
        if not self.variants:
            raise ParameterError(f"study {self.name!r}: no runs (the study has 0 variants)")
        if not (isinstance(self.chunk_size, int) and 1 <= self.chunk_size <= 100_000):
            raise ParameterError(f"chunk_size = {self.chunk_size!r}: valid range "
                                 "1 ≤ chunk_size ≤ 100000")

    @property
    def n_chunks(self) -> int:
        return math.ceil(len(self.variants) / self.chunk_size)

    def chunk(self, i: int) -> tuple[int, tuple[Variant, ...]]:
        """(index of the first run, variants) of chunk i."""
        start = i * self.chunk_size
        return start, self.variants[start:start + self.chunk_size]

    def key(self) -> str:
        """Hash of everything that determines the results and the file layout."""
        from .. import __version__
        from ..io.scenario import scenario_to_toml

        h = hashlib.sha256()
        head = {"kind": self.kind, "name": self.name, "chunk_size": self.chunk_size,
                "traces": self.traces, "n": len(self.variants), "flexarm": __version__,
                "config": self.config}
        h.update(json.dumps(head, sort_keys=True, default=str).encode())
        h.update(scenario_to_toml(self.base).encode())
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
        from ..io.design import controller_model
        from .summary import summarize

        return {**summarize(self.table, **kw),
                "controller_model": controller_model(self.plan.base)}
