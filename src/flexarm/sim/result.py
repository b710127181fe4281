"""The result of a closed-loop run: named signals with units, events, status."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import SimulationError
from ..plant.layout import EVENT_NAMES
from ._kernel import SIGNALS
from .status import Status


@dataclass(frozen=True)
class Event:
    """A located mode switch: its time [s], kind (``EVENT_NAMES``) and the plant state where
    the event function crossed zero (before the reset)."""

    time: float
    kind: str
    state: Any = None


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
    #: metrics accumulated inside the kernel (:mod:`flexarm.sim._online_metrics`, A_* slots)
    kernel_metrics: Any = None
    #: the configuration those metrics were accumulated with (``mc``, M_* slots)
    kernel_metric_config: Any = None
    #: units and long names of the controller internals, as the controller declares them
    internal_units: dict[str, tuple[str, str]] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=lambda: {n: u for n, u, _ in SIGNALS})
    long_names: dict[str, str] = field(default_factory=lambda: {n: d for n, _, d in SIGNALS})
    #: filled in by :func:`flexarm.run`: the record ``flexarm run --json`` prints (metrics,
    #: message, verdict as a dict), the task verdict and the scenario that ran
    metrics: dict | None = None
    verdict: Any = None
    scenario: Any = None

    # ---------------------------------------------------------------- access
    @property
    def t(self) -> np.ndarray:
        return self.signals["time"]

    @property
    def log_every(self) -> int:
        """The trace's stride in samples (``sim.log_every``; 1: every sample logged)."""
        return int(getattr(self.settings, "log_every", 1) or 1)

    @property
    def success(self) -> bool:
        return self.status == Status.COMPLETED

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
        """Signals and controller internals as a :class:`pandas.DataFrame` indexed by time [s]."""
        import pandas as pd

        data = {k: v for k, v in self.signals.items() if k != "time"}
        data.update(self.internals)
        return pd.DataFrame(data, index=pd.Index(self.t, name="time"))

    def to_xarray(self):
        """Signals, controller internals and events as an :class:`xarray.Dataset`.

        Every variable has ``units`` and ``long_name``; mode flags (``contact``, ``slip``,
        ``fict_contact``) are stored as ``int8`` with CF ``flag_values``/``flag_meanings``;
        events are the ``event_time``/``event_kind`` variables along dimension ``event``.
        Attributes ``status`` and ``message``. Provenance is added by
        :func:`flexarm.io.results.result_dataset`.
        """
        import xarray as xr

        coords = {"time": ("time", self.t, {"units": "s", "long_name": "time t_k = k T"})}
        data_vars = {}

        def add(name, values, units, long_name):
            attrs = {"units": units, "long_name": long_name}
            if name in MODE_FLAGS:
                values = np.asarray(values).astype(np.int8)
                flag_values, meanings = MODE_FLAGS[name]
                attrs["flag_values"] = np.asarray(flag_values, dtype=np.int8)
                attrs["flag_meanings"] = meanings
            data_vars[name] = ("time", values, attrs)

        for name, values in self.signals.items():
            if name != "time":
                add(name, values, self.units.get(name, "1"), self.long_names.get(name, name))
        for name, values in self.internals.items():
            units, long_name = self.internal_units.get(name, ("1", name))
            add(name, values, units, f"controller internal: {long_name}")
        codes = {kind: i for i, kind in enumerate(EVENT_NAMES)}
        data_vars["event_time"] = ("event", np.array([e.time for e in self.events], dtype=float),
                                   {"units": "s", "long_name": "time of a located mode switch"})
        data_vars["event_kind"] = (
            "event", np.array([codes[e.kind] for e in self.events], dtype=np.int8),
            {"units": "1", "long_name": "kind of mode switch",
             "flag_values": np.arange(len(EVENT_NAMES), dtype=np.int8),
             "flag_meanings": " ".join(EVENT_NAMES)})
        return xr.Dataset(data_vars, coords=coords, attrs={"status": self.status,
                                                           "message": self.message})


#: mode flags stored as integers: name → (flag values, CF flag_meanings)
MODE_FLAGS = {
    "contact": ((0, 1), "free contact"),
    "slip": ((-1, 0, 1), "slipping_backwards stuck slipping_forwards"),
    "fict_contact": ((0, 1), "free contact"),
}
