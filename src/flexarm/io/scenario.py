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

import re
import tomllib
from importlib import resources
from pathlib import Path


from ..errors import ParameterError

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

def build(s: Scenario):
    """(plant, controller, settings) for :func:`flexarm.sim.engine.simulate`."""
    return s.plant, s.controller, s.sim

def run_options(s: Scenario) -> dict:
    """The keyword arguments of :func:`~flexarm.sim.engine.simulate` (and, each as a
    one-element list, of :func:`~flexarm.sim.batch.simulate_batch`) a scenario sets beyond
    (plant, controller, settings): its initial state, its sensors, its metric windows."""
    return {"initial": s.initial, "sensors": s.sensors,
            "metric_windows": (s.metrics.t_c, s.metrics.t_p)}

def run_scenario(s: Scenario, *, method: str = "compiled", raise_on_failure: bool = False):
    """Simulate a scenario; returns the :class:`~flexarm.sim.result.SimulationResult`."""
    from ..sim.cost import check_log_memory
    from ..sim.engine import simulate

    plant, controller, settings = build(s)
    check_log_memory(settings, controller)  # before anything is allocated
    return simulate(plant, controller, settings, method=method, raise_on_failure=raise_on_failure,
                    **run_options(s))

def scenario_metrics(s: Scenario, result):
    """:func:`flexarm.analysis.metrics.paper_metrics` with the scenario's windows."""
    from ..analysis.metrics import paper_metrics

    return paper_metrics(result, t_c=s.metrics.t_c, t_p=s.metrics.t_p, t_f=s.sim.duration)
