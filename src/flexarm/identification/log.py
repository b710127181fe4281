"""An experiment's log: what a rig recorded, read and checked.

A log is a table sampled on a uniform time grid: the time [s], the voltage applied to the
servo-amplifier [V] and any of the measured signals (:data:`MEASURED`). It is read from

- a CSV file with one header row naming its columns: ``time``, ``voltage`` (or
  ``applied_voltage``) and signal names, each optionally with its unit in brackets
  (``motor_angle [rad]``, ``motor_angle [deg]``, ``coupling_torque [N m]``) — the CSV
  ``flexarm run --csv`` writes is such a log; a unit left out is the SI one;
- a flexarm result file (``.nc``, ``flexarm run -o run.nc``).

Every problem is a :class:`~flexarm.errors.ParameterError` of one line naming the file,
the column and the row: a missing time or voltage column, no measured signal, a cell that
is not a number or not finite, time not increasing or not uniform (the log is not
resampled: resample it on a uniform grid before), fewer than :data:`MIN_SAMPLES` rows.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._atomic import atomic_write
from ..errors import ParameterError
from ..io.results import read_run

__all__ = ["MEASURED", "MIN_SAMPLES", "ExperimentLog", "read_log", "write_log"]

#: the signals a log may hold beside time and voltage, with their SI units
MEASURED: dict[str, str] = {
    "motor_angle": "rad", "motor_rate": "rad/s", "tip_angle": "rad", "tip_rate": "rad/s",
    "contact_force": "N", "coupling_torque": "N m"}
#: fewest rows a log may have
MIN_SAMPLES = 100
#: |Δt − the median step| above this fraction of the step is not a uniform grid
UNIFORM_RTOL = 1e-3

_TIME = ("time", "t")
_VOLTAGE = ("voltage", "applied_voltage", "u")
#: units a header may state, as (the SI unit they are, factor to it)
_UNITS = {
    "s": ("s", 1.0), "v": ("V", 1.0), "rad": ("rad", 1.0), "deg": ("rad", math.pi / 180),
    "rad/s": ("rad/s", 1.0), "deg/s": ("rad/s", math.pi / 180), "n": ("N", 1.0),
    "n m": ("N m", 1.0), "n·m": ("N m", 1.0), "nm": ("N m", 1.0), "n*m": ("N m", 1.0)}
_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[([^\]]*)\])?\s*$")


@dataclass(frozen=True)
class ExperimentLog:
    """A checked log: ``t`` (uniform, from 0 or not), ``voltage`` and ``signals`` by name
    (SI units, :data:`MEASURED`), all of one length; ``source`` names where it came from."""

    t: np.ndarray
    voltage: np.ndarray
    signals: dict[str, np.ndarray]
    source: str = "log"
    notes: tuple[str, ...] = field(default=())

    @property
    def sample_time(self) -> float:
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @property
    def duration(self) -> float:
        """The time the log spans [s] (its first sample at 0 of the simulation)."""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return int(self.t.size)


def _fail(source: str, text: str):
    raise ParameterError(f"{source}: {text}")


def _column(name: str, unit: str | None, source: str) -> tuple[str, str, float]:
    """(canonical name, SI unit, factor to SI) of a header cell."""
    key = name.strip().lower()
    if key in _TIME:
        canon, si = "time", "s"
    elif key in _VOLTAGE:
        canon, si = "voltage", "V"
    elif key in MEASURED:
        canon, si = key, MEASURED[key]
    else:
        return key, "", 1.0  # another column (e.g. a command voltage): kept out of the fit
    if unit is None or not unit.strip():
        return canon, si, 1.0
    got = _UNITS.get(" ".join(unit.strip().lower().split()))
    if got is None or got[0] != si:
        _fail(source, f"column {name!r}: unit [{unit}] is not one of "
              f"{', '.join(sorted(u for u, (s, _) in _UNITS.items() if s == si))} "
              f"(its SI unit is {si})")
    return canon, si, got[1]


def _check(source: str, t: np.ndarray, voltage: np.ndarray, signals: dict,
           row_offset: int) -> ExperimentLog:
    if t.size < MIN_SAMPLES:
        _fail(source, f"{t.size} samples; a log needs at least {MIN_SAMPLES}")
    for name, col in (("time", t), ("voltage", voltage), *signals.items()):
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            _fail(source, f"column {name!r}, row {bad[0] + row_offset}: "
                  f"{float(col[bad[0]])!r} is not a finite number")
    dt = np.diff(t)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        i = back[0] + 1
        _fail(source, f"column 'time', row {i + row_offset}: t = {float(t[i])!r} s is not after "
              f"the previous {float(t[i - 1])!r} s (time must increase)")
    step = float(np.median(dt))
    off = np.flatnonzero(np.abs(dt - step) > UNIFORM_RTOL * step)
    if off.size:
        i = off[0] + 1
        _fail(source, f"column 'time', row {i + row_offset}: step {float(dt[i - 1])!r} s, "
              f"not the log's {step!r} s (a uniform grid within {UNIFORM_RTOL:.1%}; resample "
              "the log onto one first)")
    return ExperimentLog(t=t, voltage=voltage, signals=signals, source=source)


def read_log(path) -> ExperimentLog:
    """Read and check a log: CSV (one header row) or a flexarm ``.nc`` result."""
    path = Path(path)
    source = str(path)
    if not path.exists():
        _fail(source, "the log file does not exist")
    if path.is_dir():
        _fail(source, "a directory, not a log file (CSV or .nc)")
    if path.suffix.lower() == ".nc":
        return _read_result(path)
    return _read_csv(path)


def _read_csv(path: Path) -> ExperimentLog:
    import pandas as pd

    source = str(path)
    with open(path, "rb") as fh:
        if b"\0" in fh.read(4096):
            _fail(source, "not a text (CSV) file")
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except UnicodeDecodeError:
        _fail(source, "not a text (CSV) file")
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        _fail(source, f"not a CSV table ({' '.join(str(exc).split())[:120]})")
    columns: dict[str, np.ndarray] = {}
    for head in frame.columns:
        m = _HEADER.match(str(head))
        if m is None:
            _fail(source, f"header {head!r}: expected a name with an optional [unit], e.g. "
                  "'motor_angle [rad]'")
        canon, si, factor = _column(m.group(1), m.group(2), source)
        if not si:
            continue
        if canon in columns:
            _fail(source, f"column {canon!r} is given twice")
        text = frame[head]
        values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(np.isnan(values) & (text.str.strip().str.lower() != "nan"))
        if bad.size:
            _fail(source, f"column {head!r}, row {bad[0] + 2}: {text.iloc[bad[0]]!r} is not a "
                  "number")
        columns[canon] = values * factor
    return _assemble(source, columns, row_offset=2)  # row 1 is the header


def _assemble(source: str, columns: dict, row_offset: int) -> ExperimentLog:
    if "time" not in columns:
        _fail(source, f"no time column (one of {', '.join(_TIME)}, in s)")
    if "voltage" not in columns:
        _fail(source, f"no voltage column (one of {', '.join(_VOLTAGE)}, in V): the input "
              "applied to the amplifier")
    signals = {k: v for k, v in columns.items() if k in MEASURED}
    if not signals:
        _fail(source, f"no measured signal (columns named {', '.join(MEASURED)})")
    return _check(source, columns["time"], columns["voltage"], signals, row_offset)


def _read_result(path: Path) -> ExperimentLog:
    ds = read_run(path)
    columns = {"time": np.asarray(ds["time"].values, dtype=float)}
    if "applied_voltage" in ds:
        columns["voltage"] = np.asarray(ds["applied_voltage"].values, dtype=float)
    for name in MEASURED:
        if name in ds and ds[name].dims == ("time",):
            columns[name] = np.asarray(ds[name].values, dtype=float)
    return _assemble(str(path), columns, row_offset=0)


def write_log(path, t, voltage, signals: dict) -> Path:
    """Write a log as CSV (``time [s]``, ``voltage [V]``, then ``name [unit]``), atomically."""
    import pandas as pd

    frame = pd.DataFrame({"time [s]": np.asarray(t, dtype=float),
                          "voltage [V]": np.asarray(voltage, dtype=float)})
    for name, values in signals.items():
        if name not in MEASURED:
            raise ParameterError(f"write_log: {name!r} is not a measured signal; valid: "
                                 f"{', '.join(MEASURED)}")
        frame[f"{name} [{MEASURED[name]}]"] = np.asarray(values, dtype=float)
    return atomic_write(Path(path), lambda tmp: frame.to_csv(tmp, index=False,
                                                             float_format="%.17g"))
