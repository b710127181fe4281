"""Scenario files: one TOML file names a complete closed-loop run.

This module reads and writes the files (and runs a scenario); what a resolved scenario is
lives in :mod:`flexarm.io.schema`, the resolution of a sparse table into one (files and
``--set`` alike, no I/O) in :mod:`flexarm.io.resolve`. Both are re-exported here.

Plant, controller, sampling and metric windows.

A scenario file is *sparse*: it names a preset and overrides what differs from it.

.. code-block:: toml

    name = "paper-08"
    description = "..."
    preset = "paper"                 # "paper" (Tables I/II per degree → SI, spec §1) or "table1_si"

    [plant.environment]              # the true plant: sections motor/friction/link/environment,
    contact_ratio = 0.8              # fields named as in flexarm.params
    surface_angle_deg = 25.0         # any angle field may be given in degrees with a _deg suffix

    [nominal.motor]                  # the controller's model is the plant above except what
    viscous_friction = 0.06          # [nominal] states: a mismatch on purpose (flexarm.io.design)

    [controller]                     # kind: a registered controller (default "apidsmc"); then
    kind = "apidsmc"                 # its fields (APIDSMC: any field except nominal)
    observer = true
    desired_force = 20.0

    [controller.trajectory]          # optional; default the paper's eq. (56)
    kind = "paper"

    [sim]                            # flexarm.params.SimSettings
    sample_time = 0.001
    duration = 10.0

    [metrics]                        # windows of eq. (54); t_c = "contact": the first contact
    t_c = 3.0
    t_p = 4.5

    [sensors]                        # flexarm.params.SensorParams (default: ideal, the paper's)
    encoder_resolution_deg = 0.01    # θm quantum; also velocity, torque_noise_std, seed, …

    [initial]                        # flexarm.params.InitialState (default: at rest at zero)
    motor_angle_deg = 1.0

Decisions (not forced by the issue):

* A :class:`Scenario` is **resolved**: it holds complete parameter objects (``plant``,
  ``controller`` with its ``nominal``, ``sim``, ``metrics``), every default filled in from
  the preset, all in SI. Two files that mean the same run load to equal scenarios.
* Loading resolves in this order: preset defaults, then the file's tables (deep merge),
  then validation of the whole, once. Controller defaults follow the preset (for
  ``table1_si`` the per-degree rule is not applied, so F_d = 20/g N etc.).
* ``X_deg`` is accepted for the fields whose unit is rad, rad/s or rad/s² (taken from the
  field descriptions of the parameter classes); it is converted with ``math.radians``
  once at load. Giving both ``X`` and ``X_deg`` is an error. :func:`scenario_to_toml`
  writes radians (exact round trip) with the degrees in a comment.
* ``name`` defaults to the file's stem; ``description`` to "".
* ``metrics.t_p`` must lie in (t_c, t_f) with t_f = ``sim.duration`` (the paper's t_p ∈ (t_c, t_f)).
* :func:`apply_overrides` changing ``preset`` re-resolves: every field that differed from
  the *old* preset's default is kept, every other field takes the *new* preset's default,
  then the other ``--set`` values apply.
* Errors are :class:`flexarm.errors.ParameterError` with one line per problem, each naming
  the source (file or ``--set``), the key path as written, the value and the valid range.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np


from .. import __version__
from ..analysis.metrics import scenario_metrics
from ..errors import ParameterError
from ..sim.run import build, run_options, run_scenario

from .resolve import (
    apply_overrides,
    key_lines,
    scenario_from_dict,
)
from .schema import (
    MetricWindows,
    SCENARIO_PACKAGE,
    Scenario,
    _Commented,
    _scenario_table,
    _toml_value,
)

__all__ = [
    "MetricWindows",
    "Scenario",
    "apply_overrides",
    "build",
    "key_lines",
    "list_scenarios",
    "load_scenario",
    "run_options",
    "run_scenario",
    "scenario_from_dict",
    "scenario_metrics",
    "scenario_to_toml",
]


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``flexarm/scenarios``, sorted."""
    root = resources.files(SCENARIO_PACKAGE)
    return sorted(p.name[: -len(".toml")] for p in root.iterdir() if p.name.endswith(".toml"))

def _locate(name_or_path) -> tuple[str, str, str]:
    """(text, source description, default name) of a shipped name or a file path."""
    p = Path(name_or_path)
    looks_like_path = (isinstance(name_or_path, Path) or str(name_or_path).endswith(".toml")
                       or "/" in str(name_or_path) or "\\" in str(name_or_path))
    if p.is_file() or looks_like_path:
        if p.is_dir():
            raise ParameterError(f"scenario {str(p)!r} is a directory: give a scenario .toml "
                                 "file or a shipped name (flexarm list)")
        if not p.is_file():
            raise ParameterError(f"scenario file {str(p)!r} does not exist")
        try:
            return p.read_text(encoding="utf-8"), str(p), p.stem
        except (OSError, UnicodeDecodeError) as exc:
            raise ParameterError(f"{p}: cannot read the scenario file: {exc}") from None
    name = str(name_or_path)
    shipped = resources.files(SCENARIO_PACKAGE) / f"{name}.toml"
    if not re.fullmatch(r"[A-Za-z0-9_.+-]+", name) or not shipped.is_file():
        raise ParameterError(
            f"unknown scenario {name!r}: shipped scenarios are {', '.join(list_scenarios())}; "
            "or give the path of a .toml file")
    return shipped.read_text(encoding="utf-8"), f"scenario {name} ({shipped})", name

def load_scenario(name_or_path) -> Scenario:
    """Load a shipped scenario by name (``paper-08``) or a scenario file by path."""
    text, source, stem = _locate(name_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{source}: not valid TOML: {exc}") from None
    return scenario_from_dict(data, source=source, default_name=stem, lines=key_lines(text))

def _emit(table: dict, prefix: str, lines: list[str]) -> None:
    scalars = [(k, v) for k, v in table.items() if not isinstance(v, dict)]
    tables = [(k, v) for k, v in table.items() if isinstance(v, dict)]
    if prefix and (scalars or not tables):
        lines.append("")
        lines.append(f"[{prefix}]")
    for key, value in scalars:
        comment = ""
        if isinstance(value, _Commented):
            value, comment = value.value, f"  # {value.comment}"
        if value is None:
            lines.append(f"# {key}: not set (default)")
            continue
        lines.append(f"{key} = {_toml_value(value)}{comment}")
    for key, value in tables:
        _emit(value, f"{prefix}.{key}" if prefix else key, lines)

def scenario_to_toml(s: Scenario) -> str:
    """The resolved scenario as TOML: every field written, SI units (angles in rad).

    Loading the text back (:func:`load_scenario` on a file, or ``tomllib`` +
    :func:`scenario_from_dict`) gives an equal :class:`Scenario`. Fields that are unset
    (``sim.substeps`` = automatic) are written as comments.
    """
    lines = [(f"# flexarm scenario {s.name!r}, resolved: every default filled in, SI units "
             "(angles in rad, degrees in comments)")]
    table = _scenario_table(s)
    _emit(table, "", lines)
    at = next(i for i, line in enumerate(lines) if line.startswith("[nominal"))
    lines.insert(at, "# the controller's model is the plant above, except the values stated in "
                     "[nominal] (a mismatch on purpose): " +
                 ("each marked with the plant's value" if table["nominal"] else "none"))
    return "\n".join(lines) + "\n"

def run_summary(s, result, metrics, verdict) -> dict:
    """The record of one run: ``flexarm run --json``'s object (metrics, message, the
    scenario's λ, observer and F_d, the verdict as a dict, the flexarm version)."""
    return {
        "scenario": s.name, **metrics.to_dict(), "message": result.message,
        "contact_ratio": s.plant.environment.contact_ratio,
        "observer": getattr(s.controller, "observer", None),
        "desired_force_N": s.controller.desired_force,
        "verdict": verdict.to_dict(), "flexarm_version": __version__,
    }


def format_value(value) -> str:
    """A value as a TOML literal for :func:`flexarm.io.scenario.apply_overrides`."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        return json.dumps(value)
    raise ParameterError(f"cannot set a value of type {type(value).__name__}: {value!r}")


def override_literal(key: str, value) -> str:
    """A Python value as the TOML literal ``--set`` takes (strings quoted)."""
    if isinstance(value, (str, bool, int, float)) or (hasattr(value, "dtype")
                                                      and getattr(value, "ndim", 1) == 0):
        return format_value(value)
    raise ParameterError(f"overrides[{key!r}] = {value!r}: give a number, a bool or a string "
                         "(as flexarm run --set takes)")


def override_items(overrides: Mapping[str, Any] | Sequence[str] | None) -> list[str]:
    """``{key: value}`` (or ``["key=value", …]``, as the command line) → ``--set`` items."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return [f"{k}={override_literal(k, v)}" for k, v in overrides.items()]
    if isinstance(overrides, str):
        raise ParameterError(f"overrides = {overrides!r}: give a mapping {{key: value}} or a "
                             "list of 'key=value' items")
    return [str(o) for o in overrides]


def scenario_of(scenario, overrides=None):
    """The :class:`~flexarm.io.scenario.Scenario` of a name, a path or a Scenario, with the
    overrides applied (as ``--set``)."""
    if isinstance(scenario, Scenario):
        s = scenario
    elif isinstance(scenario, (str, Path)):
        s = load_scenario(scenario)
    else:
        raise ParameterError(f"scenario = {scenario!r}: give a shipped name ('paper-08'), a "
                             ".toml path or a flexarm Scenario")
    sets = override_items(overrides)
    return apply_overrides(s, sets) if sets else s
