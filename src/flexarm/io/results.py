"""Result files: a run's traces with its provenance (NetCDF), a spreadsheet copy (CSV), replay.

A result file is written by ``flexarm run SCENARIO -o run.nc`` (or :func:`write_netcdf`):

* one NetCDF-4 file through xarray's ``h5netcdf`` engine, dimension ``time`` (the sample
  instants t_k = k·T, coordinate in s) and ``event`` (located mode switches);
* every variable carries ``units`` and ``long_name``; mode flags (``contact``, ``slip``,
  ``fict_contact``, ``event_kind``) are ``int8`` with CF ``flag_values``/``flag_meanings``;
* the global attributes are the provenance (:func:`provenance`): the resolved scenario as
  TOML text (``scenario_toml``, loads back to the identical scenario), the integration
  method, flexarm's and the dependencies' versions, Python, platform, the seed, a UTC
  timestamp and the command line.

``flexarm replay run.nc`` (:func:`replay`) rebuilds the scenario from ``scenario_toml``,
reruns it with the recorded method and compares every variable bit for bit.

Every file is written whole or not at all: into a temporary file in the destination's
directory, then renamed over the destination with :func:`os.replace` (atomic on POSIX).
An output that cannot be written raises :class:`OutputError` (a ``ParameterError``: bad
input, exit code 2) *before* any simulation runs when :func:`check_writable` is used.
"""

from __future__ import annotations

import json
import platform
import sys
import tempfile
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _dist_version
from pathlib import Path

from .._atomic import atomic_write, write_bytes
from ..analysis.verdict import run_verdict
from ..errors import ParameterError

__all__ = [
    "FORMAT", "OutputError", "ReplayReport", "atomic_write", "check_writable", "provenance",
    "read_run", "replay", "result_dataset", "scenario_of", "versions", "write_csv",
    "write_netcdf",
]

#: value of the ``format`` attribute of a result file (bumped when the layout changes)
FORMAT = "flexarm-run/1"
ENGINE = "h5netcdf"

#: distributions reported by :func:`versions`, in this order
DEPENDENCIES = ("numpy", "scipy", "numba", "llvmlite", "pydantic", "xarray", "h5netcdf", "h5py",
                "pandas", "matplotlib", "typer", "rich")


class OutputError(ParameterError):
    """An output file or directory cannot be written (bad input: exit code 2)."""


# --------------------------------------------------------------------------- provenance
def _version(dist: str) -> str:
    try:
        return _dist_version(dist)
    except PackageNotFoundError:
        return "not installed"


def versions() -> dict[str, str]:
    """Python, platform, flexarm and dependency versions (read from metadata, nothing imported)."""
    out = {"python": platform.python_version(), "implementation": platform.python_implementation(),
           "platform": platform.platform(), "machine": platform.machine(),
           "flexarm": _version("flexarm")}
    out.update({name: _version(name) for name in DEPENDENCIES})
    return out


def _command_line() -> str:
    import shlex

    return shlex.join(["flexarm", *sys.argv[1:]]) if sys.argv else ""


def provenance(scenario, result=None, *, command: str | None = None) -> dict[str, str | int]:
    """Global attributes recording where a run came from (all values str or int)."""
    from .scenario import scenario_to_toml  # deferred: numba

    v = versions()
    attrs: dict[str, str | int] = {
        "title": f"flexarm run of scenario {scenario.name}",
        "Conventions": "CF-1.10",
        "format": FORMAT,
        "scenario_name": scenario.name,
        "scenario_description": scenario.description,
        "scenario_toml": scenario_to_toml(scenario),
        "flexarm_version": v["flexarm"],
        "versions": json.dumps(v, sort_keys=True),
        "python": v["python"],
        "platform": v["platform"],
        # the paper's runs have no randomness; this is the seed of the (ideal) sensor model
        "seed": int(getattr(getattr(result, "sensors", None), "seed", 0) or 0),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": command if command is not None else _command_line(),
    }
    if result is not None:
        attrs.update(method=result.method, substeps=int(result.substeps),
                     status=result.status, message=result.message,
                     events_lost=int(result.events_lost))

        verdict = run_verdict(scenario, result)
        attrs.update(task="done" if verdict.passed else "failed",
                     verdict=json.dumps(verdict.to_dict(), sort_keys=True))
    return attrs


def result_dataset(result, scenario, *, command: str | None = None):
    """The run as an :class:`xarray.Dataset` with provenance attributes."""
    ds = result.to_xarray()
    ds.attrs.update(provenance(scenario, result, command=command))
    return ds


# --------------------------------------------------------------------------- writing
def check_writable(path, *, directory: bool = False, create: bool = True) -> Path:
    """Make sure ``path`` (a file, or a directory when ``directory``) can be written.

    Creates the directory (or the file's parent) if needed and probes it with a temporary
    file; with ``create=False`` creates nothing and probes the nearest existing directory
    above it instead (for a writer that makes the directory itself, later). Raises
    :class:`OutputError` naming the path and the reason.
    """
    path = Path(path)
    target = path if directory else path.parent
    if not directory and path.is_dir():
        raise OutputError(f"output {str(path)!r} is a directory, expected a file name")
    if directory and path.exists() and not path.is_dir():
        raise OutputError(f"output {str(path)!r} is an existing file, expected a directory")
    for above in (target, *target.parents):  # the first existing ancestor must be a directory
        if above.exists():
            if not above.is_dir():
                raise OutputError(f"cannot write output {str(path)!r}: {str(above)!r} is a "
                                  "file, not a directory")
            if not create:
                target = above
            break
    try:
        if create:
            target.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=target, prefix=".flexarm-probe-"):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise OutputError(f"cannot write output {str(path)!r}: {reason}") from None
    return path


def write_text(path, text: str) -> Path:
    """Write a text file (UTF-8) atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_netcdf(result, scenario, path, *, command: str | None = None) -> Path:
    """Write the run, with provenance, to a NetCDF file (h5netcdf engine), atomically."""
    ds = result_dataset(result, scenario, command=command)
    encoding = {name: {"zlib": True, "complevel": 4} for name in ds.data_vars
                if ds[name].dtype.kind == "f"}
    # built in memory, then written as plain bytes: a failing disk is one OSError here
    data = ds.to_netcdf(engine=ENGINE, encoding=encoding, invalid_netcdf=False)
    return write_bytes(path, data)


def write_csv(result, path) -> Path:
    """Write the traces as CSV for a spreadsheet: a ``time [s]`` column, then ``name [unit]``."""
    ds = result.to_xarray()
    names = [n for n in ds.data_vars if ds[n].dims == ("time",)]
    frame = ds[names].to_dataframe()
    frame.index.name = "time [s]"
    frame.columns = [f"{n} [{ds[n].attrs.get('units', '1')}]" for n in names]
    return atomic_write(path, lambda tmp: frame.to_csv(tmp, float_format="%.17g"))


# --------------------------------------------------------------------------- reading, replay
def read_run(path):
    """Open a result file (loaded into memory). Raises ParameterError for a non-result file."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"result file {str(path)!r} does not exist")
    try:
        with xr.open_dataset(path, engine=ENGINE, mask_and_scale=False,
                             decode_times=False) as ds:
            ds = ds.load()
    except Exception as exc:  # h5py/h5netcdf raise assorted OSError/ValueError subclasses
        raise ParameterError(f"{path}: not a NetCDF result file ({type(exc).__name__}: "
                             f"{exc})") from None
    if ds.attrs.get("format") != FORMAT or "scenario_toml" not in ds.attrs:
        raise ParameterError(f"{path}: not a flexarm result file (format attribute "
                             f"{ds.attrs.get('format')!r}, expected {FORMAT!r})")
    return ds


def scenario_of(ds, *, source: str = "result file"):
    """The :class:`~flexarm.io.scenario.Scenario` recorded in a result dataset."""
    import tomllib

    from .scenario import scenario_from_dict  # deferred: numba

    try:
        data = tomllib.loads(ds.attrs["scenario_toml"])
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{source}: its scenario_toml is not valid TOML: {exc}") from None
    return scenario_from_dict(data, source=f"{source} (scenario_toml)")


@dataclass
class ReplayReport:
    """Outcome of :func:`replay`: ``identical`` when every variable matches bit for bit."""

    path: Path
    scenario: str
    compared: list[str] = field(default_factory=list)
    mismatches: list[str] = field(default_factory=list)
    recorded: dict = field(default_factory=dict)

    @property
    def identical(self) -> bool:
        return not self.mismatches


def _difference(name: str, old, new) -> str | None:
    import numpy as np

    a, b = np.asarray(old), np.asarray(new)
    if a.shape != b.shape:
        return f"{name}: shape {a.shape} recorded, {b.shape} replayed"
    if a.dtype != b.dtype:
        return f"{name}: dtype {a.dtype} recorded, {b.dtype} replayed"
    if np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
        return None
    diff = np.flatnonzero(~((a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind == "f"
                            else a == b))
    first = int(diff[0])
    worst = float(np.nanmax(np.abs(a.astype(float) - b.astype(float))))
    return (f"{name}: {diff.size} of {a.size} values differ (first at index {first}, "
            f"max |difference| {worst:.3g})")


def replay(path) -> ReplayReport:
    """Rerun the run recorded in ``path`` and compare every variable exactly."""
    from .scenario import run_scenario  # deferred: numba

    ds = read_run(path)
    scenario = scenario_of(ds, source=str(path))
    result = run_scenario(scenario, method=str(ds.attrs.get("method", "compiled")))
    new = result.to_xarray()
    report = ReplayReport(Path(path), scenario.name,
                          recorded={k: ds.attrs.get(k) for k in ("created", "command",
                                                                  "flexarm_version", "status")})
    for name in [*ds.coords, *ds.data_vars]:
        report.compared.append(name)
        if name not in new.variables:
            report.mismatches.append(f"{name}: recorded but not produced by the replay")
            continue
        problem = _difference(name, ds[name].values, new[name].values)
        if problem:
            report.mismatches.append(problem)
    for name in new.data_vars:
        if name not in ds.variables:
            report.mismatches.append(f"{name}: produced by the replay but not recorded")
    if ds.attrs.get("status") != result.status:
        report.mismatches.append(f"status: {ds.attrs.get('status')!r} recorded, "
                                 f"{result.status!r} replayed")
    return report
