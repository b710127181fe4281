"""The result of a closed-loop run: named signals with units, events, status."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import SimulationError
from ..plant.layout import EVENT_NAMES
from .kernel import SIGNALS


@dataclass(frozen=True)
class Event:
    time: float
    kind: str


@dataclass(frozen=True)
class SimulationResult:
    """Signals sampled at t_k = k·T (row k: plant at t_k and the command u_k).

    ``status`` is ``"completed"``, ``"diverged"`` (non-finite or out-of-bounds
    state; the log stops at the last good sample) or ``"failed"`` (too many
    events within one sample). ``message`` explains, with time and mode.
    """

    signals: dict[str, np.ndarray]
    internals: dict[str, np.ndarray]
    events: tuple[Event, ...]
    status: str
    message: str
    plant: Any
    settings: Any
    controller: Any
    method: str
    substeps: int
    final_state: np.ndarray
    events_lost: int = 0
    sensors: Any = None
    #: metrics accumulated inside the kernel (:mod:`flexarm.sim.online_metrics`, A_* slots)
    kernel_metrics: Any = None
    units: dict[str, str] = field(default_factory=lambda: {n: u for n, u, _ in SIGNALS})
    long_names: dict[str, str] = field(default_factory=lambda: {n: d for n, _, d in SIGNALS})

    # ---------------------------------------------------------------- access
    @property
    def t(self) -> np.ndarray:
        return self.signals["time"]

    @property
    def success(self) -> bool:
        return self.status == "completed"

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.signals:
            return self.signals[name]
        if name in self.internals:
            return self.internals[name]
        raise KeyError(
            f"{name!r} is not a signal of this result; signals: {sorted(self.signals)}, "
            f"controller internals: {sorted(self.internals)}"
        )

    def event_times(self, kind: str) -> np.ndarray:
        if kind not in EVENT_NAMES:
            raise ValueError(f"kind = {kind!r}: valid event kinds are {list(EVENT_NAMES)}")
        return np.array([e.time for e in self.events if e.kind == kind])

    @property
    def contact_time(self) -> float:
        """Time of the first contact [s] (NaN if the arm never touched the surface)."""
        times = self.event_times("contact")
        return float(times[0]) if times.size else float("nan")

    def raise_for_status(self) -> SimulationResult:
        if not self.success:
            raise SimulationError(self.message, result=self)
        return self

    # ---------------------------------------------------------------- export
    def to_pandas(self):
        import pandas as pd

        data = {k: v for k, v in self.signals.items() if k != "time"}
        data.update(self.internals)
        return pd.DataFrame(data, index=pd.Index(self.t, name="time"))

    def to_xarray(self):
        import xarray as xr

        coords = {"time": ("time", self.t, {"units": "s", "long_name": "time"})}
        data_vars = {}
        for name, values in self.signals.items():
            if name == "time":
                continue
            values = values.astype(np.int8) if name in ("contact", "slip") else values
            data_vars[name] = ("time", values,
                               {"units": self.units[name], "long_name": self.long_names[name]})
        for name, values in self.internals.items():
            data_vars[name] = ("time", values, {"long_name": f"controller internal {name}"})
        return xr.Dataset(data_vars, coords=coords, attrs={"status": self.status,
                                                           "message": self.message})
