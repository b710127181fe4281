"""Scenario files: one TOML file names a complete closed-loop run.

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

    [metrics]                        # windows of eq. (54)
    t_c = 3.0
    t_p = 4.5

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

import copy
import math
import re
import tomllib
import typing
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, ValidationError, model_validator

from .._validation import _HINTS, Frozen
from ..control.apidsmc import APIDSMC
from ..control.registry import controller_class, name_of
from ..errors import ParameterError
from ..params import (
    DEG_PER_RAD,
    PRESETS,
    PlantParams,
    SimSettings,
    plant_preset,
)
from .design import drop_unread, expand_design, mismatch, unread_problems

__all__ = [
    "MetricWindows",
    "Scenario",
    "apply_overrides",
    "build",
    "key_lines",
    "list_scenarios",
    "load_scenario",
    "run_scenario",
    "scenario_from_dict",
    "scenario_metrics",
    "scenario_to_toml",
]

SCENARIO_PACKAGE = "flexarm.scenarios"
_DEG = "_deg"
#: a field takes a _deg suffix when its description's unit is one of these
_ANGLE_UNIT = re.compile(r"\[rad(/s²?)?\]")


class MetricWindows(Frozen):
    """Windows of the paper's criteria, eq. (54)."""

    t_c: float = Field(3.0, ge=0, description="end of the position window of e_p [s]")
    t_p: float = Field(4.5, ge=0, description="start of the force window of e_f [s]")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.t_p > self.t_c:
            raise ValueError(f"t_p = {self.t_p!r} must be > t_c = {self.t_c!r} "
                             "(the paper's t_p ∈ (t_c, t_f))")
        return self


class Scenario(Frozen):
    """A resolved closed-loop run: true plant, controller (with its nominal plant), sampling.

    Build one with :func:`load_scenario` (file or shipped name) or :func:`scenario_from_dict`
    (sparse overrides of a preset); constructing it directly needs complete objects.
    """

    name: str = Field(min_length=1, description="short name, e.g. paper-08")
    description: str = Field("", description="one line saying what the run is")
    preset: Literal["paper", "table1_si"] = Field("paper", description="defaults taken from")
    plant: PlantParams = Field(description="the true plant (Block I)")
    controller: Any = Field(description="a compiled controller (by default the paper's APIDSMC "
                            "+ DO); [controller] kind names it (flexarm.control.registry)")
    sim: SimSettings = Field(default_factory=SimSettings, description="sampling and integration")
    metrics: MetricWindows = Field(default_factory=MetricWindows, description="eq. (54) windows")

    @model_validator(mode="after")
    def _windows_inside_run(self):
        if not self.metrics.t_p < self.sim.duration:
            raise ValueError(f"metrics.t_p = {self.metrics.t_p!r} must be < sim.duration = "
                             f"{self.sim.duration!r} (t_p ∈ (t_c, t_f))")
        return self

    @property
    def nominal(self) -> PlantParams:
        """The plant model the controller (and Block III's fictitious arm) believes in; a
        controller without a model of its own is designed on the plant itself."""
        return getattr(self.controller, "nominal", self.plant)

    @property
    def controller_kind(self) -> str:
        """The controller's registered name (``[controller] kind``)."""
        return name_of(type(self.controller))


#: top-level tables of a scenario file and the parameter class each one fills
_SECTIONS: dict[str, type[BaseModel]] = {
    "plant": PlantParams, "nominal": PlantParams, "controller": APIDSMC,
    "sim": SimSettings, "metrics": MetricWindows,
}
_TOP_SCALARS = ("name", "description", "preset")


# --------------------------------------------------------------------------- field lookup
def _model_classes(annotation) -> list[type[BaseModel]]:
    """The BaseModel classes an annotation can hold (a model, or a union of models)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [a for a in typing.get_args(annotation)
            if isinstance(a, type) and issubclass(a, BaseModel)]


_TRAJECTORY_TAGS = tuple(
    c.model_fields["kind"].default
    for c in _model_classes(APIDSMC.model_fields["trajectory"].annotation))


def _angle_fields(cls: type[BaseModel]) -> set[str]:
    return {name for name, f in cls.model_fields.items()
            if f.description and _ANGLE_UNIT.search(f.description)}


def _field_at(path: tuple[str, ...]):
    """(FieldInfo, owning class) of a user key path such as ('plant', 'link', 'length')."""
    if not path or path[0] not in _SECTIONS:
        return None, None
    cls: type[BaseModel] | None = _SECTIONS[path[0]]
    rest = list(path[1:])
    info = None
    while rest and cls is not None:
        key = rest.pop(0)
        info = cls.model_fields.get(key)
        if info is None:
            return None, None
        if not rest:
            return info, cls
        classes = _model_classes(info.annotation)
        if len(classes) > 1 and rest:  # a tagged union: pydantic's loc names the tag next
            tag = rest[0]
            match = [c for c in classes if c.model_fields.get("kind") is not None
                     and c.model_fields["kind"].default == tag]
            if match:
                rest.pop(0)
                cls = match[0]
                continue
        cls = classes[0] if len(classes) == 1 else None
    return None, None


def _range_text(info, name: str, scale: float = 1.0) -> str:
    """'valid range 0 < name < 1' (or choices) from a field's constraints."""
    if info is None:
        return ""
    lo = hi = None
    for m in info.metadata:
        for attr, side, op in (("gt", "lo", "<"), ("ge", "lo", "≤"), ("lt", "hi", "<"),
                               ("le", "hi", "≤")):
            v = getattr(m, attr, None)
            if v is not None:
                if side == "lo":
                    lo = (v * scale, op)
                else:
                    hi = (v * scale, op)
    ann = info.annotation
    if typing.get_origin(ann) is Literal:
        return "valid values " + ", ".join(repr(a) for a in typing.get_args(ann))
    if lo and hi:
        return f"valid range {lo[0]:g} {lo[1]} {name} {hi[1]} {hi[0]:g}"
    if lo:
        return f"valid range {name} {'>' if lo[1] == '<' else '≥'} {lo[0]:g}"
    if hi:
        return f"valid range {name} {hi[1]} {hi[0]:g}"
    type_name = {float: "a finite number", int: "an integer", bool: "true or false",
                 str: "a string"}.get(ann)
    return f"expected {type_name}" if type_name else ""


# --------------------------------------------------------------------------- controllers
#: the controller of a scenario whose [controller] table names no kind
DEFAULT_CONTROLLER = "apidsmc"


def _controller_cls(table: dict):
    """The controller class a ``[controller]`` table names (``kind``, default apidsmc)."""
    from ..control.base import CompiledController

    kind = table.get("kind", DEFAULT_CONTROLLER)
    if not isinstance(kind, str):
        raise ParameterError(f"controller.kind = {kind!r}: a controller name, e.g. 'apidsmc'")
    cls = controller_class(kind)
    if not (isinstance(cls, type) and issubclass(cls, CompiledController)):
        raise ParameterError(f"controller.kind = {kind!r}: {cls!r} is not a compiled "
                             "controller (flexarm.control.base.CompiledController)")
    return cls


def _has_model(cls) -> bool:
    """Whether the controller class carries a plant model of its own (a ``nominal`` field)."""
    return issubclass(cls, BaseModel) and "nominal" in cls.model_fields


def _build_controller(cls, table, design: dict, errors: list[dict]):
    """The controller object of a resolved ``[controller]`` table (None on errors)."""
    if issubclass(cls, BaseModel):
        return _validate_tree(cls, table, ("controller",), errors)
    try:  # a plain class: its for_plant takes the design plant and the table's keys
        return cls.for_plant(PlantParams(**design), **table)
    except (TypeError, ValueError) as exc:
        errors.append({"loc": ("controller",), "msg": f"{cls.__name__}: {exc}",
                       "input": table, "type": "value_error"})
        return None


def _controller_table(controller) -> dict:
    """The controller's fields as a scenario table, ``kind`` first (its model omitted)."""
    body = (_model_table(controller) if isinstance(controller, BaseModel)
            else {k: v for k, v in vars(controller).items() if not k.startswith("_")})
    body.pop("nominal", None)
    return {"kind": name_of(type(controller)), **body}


# --------------------------------------------------------------------------- resolution
def _deep_merge(base: dict, over: Any) -> Any:
    if not isinstance(over, dict):
        return copy.deepcopy(over)
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _convert_degrees(table: dict, classes: list[type[BaseModel]], path: tuple[str, ...],
                     deg_paths: dict, problems: list[str]) -> dict:
    """Replace X_deg keys by X in radians (recursively), remembering the original key."""
    out = {}
    angle = set().union(*(_angle_fields(c) for c in classes)) if classes else set()
    for key, value in table.items():
        sub = (*path, key)
        if key.endswith(_DEG) and key[: -len(_DEG)] in angle:
            base = key[: -len(_DEG)]
            where = ".".join(sub)
            if base in table:
                problems.append(f"{where}: give either {base} [rad] or {key} [deg], not both")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                problems.append(f"{where} = {value!r}: expected a finite number of degrees")
                continue
            if not math.isfinite(value):
                problems.append(f"{where} = {value!r}: must be a finite number (NaN and inf "
                                "are not allowed)")
                continue
            out[base] = math.radians(value)
            deg_paths[(*path, base)] = (key, value)
            continue
        if isinstance(value, dict):
            sub_classes = []
            for c in classes:
                f = c.model_fields.get(key)
                if f is not None:
                    sub_classes += _model_classes(f.annotation)
            value = _convert_degrees(value, sub_classes, sub, deg_paths, problems)
        out[key] = value
    return out


def _validate_tree(cls: type[BaseModel], data: dict, loc: tuple, errors: list[dict]):
    """Validate ``data`` as ``cls`` bottom-up, collecting pydantic's structured errors.

    Every parameter class is a :class:`~flexarm._validation.Frozen`, whose ``__init__``
    turns errors into one flat message (pydantic also calls it for nested models). To
    report each problem with its full key path, value and range, the nested models are
    validated first, each by ``BaseModel.__init__`` itself (what ``Frozen.__init__`` calls,
    minus the message flattening), and the parent then receives the finished objects.
    Returns the object, or None with ``errors`` extended (locs rooted at ``loc``).
    """
    values = dict(data)
    failed = set()
    for name, field in cls.model_fields.items():
        sub = values.get(name)
        classes = _model_classes(field.annotation)
        if not classes or not isinstance(sub, dict):
            continue
        if len(classes) > 1:  # tagged union (trajectory): pick the member by its kind
            match = [c for c in classes if "kind" in c.model_fields
                     and c.model_fields["kind"].default == sub.get("kind")]
            if not match:
                continue  # pydantic names the bad tag below
            sub_cls, sub_loc = match[0], (*loc, name, sub["kind"])
        else:
            sub_cls, sub_loc = classes[0], (*loc, name)
        obj = _validate_tree(sub_cls, sub, sub_loc, errors)
        if obj is None:
            failed.add(name)
        else:
            values[name] = obj
    obj = cls.__new__(cls)
    try:
        BaseModel.__init__(obj, **values)
    except ValidationError as exc:
        for err in exc.errors():
            if err["loc"] and err["loc"][0] in failed:
                continue  # already reported, with its own path, by the recursion
            errors.append({**err, "loc": (*loc, *err["loc"])})
        return None
    return None if failed else obj


def _format_errors(errors: list[dict], deg_paths: dict) -> list[str]:
    lines = []
    for err in errors:
        tagged = tuple(str(p) for p in err["loc"])
        if tagged[:2] == ("controller", "nominal"):
            tagged = ("nominal", *tagged[2:])
        # pydantic names the tag of a discriminated union (trajectory.ramp.end): drop it
        loc = tuple(p for i, p in enumerate(tagged)
                    if not (i > 0 and tagged[i - 1] == "trajectory" and p in _TRAJECTORY_TAGS))
        kind = err["type"]
        user_loc = loc
        value = err.get("input")
        scale = 1.0
        if loc in deg_paths:
            key, value = deg_paths[loc]
            user_loc = (*loc[:-1], key)
            scale = DEG_PER_RAD
        where = ".".join(user_loc) if user_loc else "scenario"
        info, _ = _field_at(tagged)
        if kind == "extra_forbidden":
            hint = ""
            if loc and loc[-1].endswith(_DEG):
                hint = " (a _deg suffix is accepted only for angle fields)"
            elif len(loc) == 1:
                hint = (f" (valid top-level keys: {', '.join(_TOP_SCALARS)} and tables "
                        f"{', '.join(f'[{s}]' for s in _SECTIONS)})")
            lines.append(f"{where}: unknown key (value {value!r}), check the spelling{hint}")
            continue
        if kind == "missing":
            lines.append(f"{where}: required key is missing")
            continue
        msg = err["msg"].removeprefix("Value error, ")
        if kind == "value_error" and (not loc or info is None):
            lines.append(f"{where}: {msg}" if loc else msg)
            continue
        if kind == "finite_number":
            msg = "must be a finite number (NaN and inf are not allowed)"
        name = user_loc[-1] if user_loc else ""
        extra = "" if kind == "literal_error" else _range_text(info, name, scale)
        if extra:
            msg += f"; {extra}"
        if info is not None and info.description:
            msg += f" ({info.description}" + (", given here in degrees" if scale != 1.0 else "")
            hint = _HINTS.get(loc[-1]) if loc else None
            if hint and kind not in ("float_type", "int_type", "bool_type"):
                msg += f"; {hint}"
            msg += ")"
        lines.append(f"{where} = {value!r}: {msg}")
    return lines


_PROBLEM_PATH = re.compile(r"^([A-Za-z0-9_-]+(?:\.[A-Za-z0-9_-]+)*)(?= = |: )")


def _with_line(problem: str, key_lines: dict | None) -> str:
    """Prefix ``problem`` (which starts with a key path) with the file line of that key.

    The line of the key itself, else of its closest enclosing table that the file names.
    """
    if not key_lines:
        return problem
    m = _PROBLEM_PATH.match(problem)
    if not m:
        return problem
    path = tuple(m.group(1).split("."))
    for n in range(len(path), 0, -1):
        if path[:n] in key_lines:
            return f"line {key_lines[path[:n]]}: {problem}"
    return problem


_BARE_OR_QUOTED = r'(?:[A-Za-z0-9_-]+|"[^"]*"|\'[^\']*\')'
_KEY = re.compile(rf"^\s*({_BARE_OR_QUOTED}(?:\s*\.\s*{_BARE_OR_QUOTED})*)\s*=")
_TABLE = re.compile(rf"^\s*\[\[?\s*({_BARE_OR_QUOTED}(?:\s*\.\s*{_BARE_OR_QUOTED})*)\s*\]")


def _split_key(dotted: str) -> tuple[str, ...]:
    parts = re.findall(rf"{_BARE_OR_QUOTED}", dotted)
    return tuple(p[1:-1] if p[:1] in "\"'" else p for p in parts)


def key_lines(text: str) -> dict[tuple[str, ...], int]:
    """Line numbers (1-based) of the tables and keys of a TOML text, by key path.

    tomllib does not report where a key was; this light scanner of ``[table]`` headers
    and ``key = value`` lines does (the file already parsed, so it is well formed).
    Keys inside inline tables and multi-line strings are not located.
    """
    out: dict[tuple[str, ...], int] = {}
    table: tuple[str, ...] = ()
    in_string = None
    for number, line in enumerate(text.splitlines(), 1):
        if in_string:
            if in_string in line:
                in_string = None
            continue
        m = _TABLE.match(line)
        if m:
            table = _split_key(m.group(1))
            out.setdefault(table, number)
            continue
        m = _KEY.match(line)
        if m:
            out.setdefault((*table, *_split_key(m.group(1))), number)
            rest = line[m.end():]
            for quote in ('"""', "'''"):
                if rest.count(quote) == 1:
                    in_string = quote
    return out


def scenario_from_dict(data: dict, *, source: str = "<dict>", default_name: str | None = None,
                       lines: dict | None = None) -> Scenario:
    """Resolve a sparse scenario (as parsed from TOML) into a :class:`Scenario`.

    ``source`` names where ``data`` came from (a file path, ``--set``) in error messages;
    ``lines`` (from :func:`key_lines` of the file's text) adds the line of each offending key.
    """
    def fail(problems: list[str]):
        raise ParameterError(f"{source}: " + "; ".join(_with_line(p, lines) for p in problems))

    if not isinstance(data, dict):
        fail([f"a scenario must be a table, got {type(data).__name__}"])
    problems: list[str] = []
    deg_paths: dict = {}
    conv: dict[str, Any] = {}
    for key, value in data.items():
        if key in _SECTIONS and isinstance(value, dict):
            classes = [_SECTIONS[key]]
            if key == "controller":
                try:
                    ctrl_cls = _controller_cls(value)
                except ParameterError as exc:
                    problems.append(str(exc))
                    continue
                classes = [ctrl_cls] if issubclass(ctrl_cls, BaseModel) else []
            if key == "controller" and "nominal" in value:
                problems.append("controller.nominal: the controller's plant model is the "
                                "[nominal] table (sections motor, friction, link, environment)")
                continue
            conv[key] = _convert_degrees(value, classes, (key,), deg_paths, problems)
        else:
            conv[key] = value
    preset = conv.get("preset", "paper")
    if preset not in PRESETS:
        problems.append(f"preset = {preset!r}: valid presets are {', '.join(map(repr, PRESETS))}")
    if problems:
        fail(problems)

    base_plant = plant_preset(preset).model_dump()
    plant = _deep_merge(base_plant, conv.get("plant", {}))
    # the controller's model is the plant, except what [nominal] states (flexarm.io.design)
    nominal_over = conv.get("nominal", {})
    problems += unread_problems(nominal_over, plant)
    if problems:
        fail(problems)
    ctrl_in = dict(conv.get("controller", {}))
    ctrl_cls = _controller_cls(ctrl_in)
    ctrl_in.pop("kind", None)
    controller = _deep_merge(ctrl_cls.preset_defaults(preset), ctrl_in)
    design = _deep_merge(plant if isinstance(plant, dict) else base_plant,
                         drop_unread(nominal_over))
    if isinstance(controller, dict) and _has_model(ctrl_cls):
        controller["nominal"] = design
    full = {k: v for k, v in conv.items() if k not in _SECTIONS}  # unknown keys reach pydantic
    full.setdefault("name", default_name if default_name is not None else "")
    full["preset"] = preset
    full["plant"] = plant
    full["controller"] = controller
    full["sim"] = conv.get("sim", {})
    full["metrics"] = conv.get("metrics", {})
    if full["name"] == "" and default_name is None:
        problems.append("name: required key is missing (a short name such as 'paper-08')")
        fail(problems)
    errors: list[dict] = []
    full["controller"] = _build_controller(ctrl_cls, controller, design, errors)
    scenario = _validate_tree(Scenario, full, (), errors)
    if errors:
        scenario = None
    if scenario is None:
        fail(_format_errors(errors, deg_paths) or ["invalid scenario"])
    return scenario


# --------------------------------------------------------------------------- files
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


# --------------------------------------------------------------------------- TOML out
class _Commented:
    __slots__ = ("comment", "value")

    def __init__(self, value, comment):
        self.value, self.comment = value, comment


def _model_table(model: BaseModel) -> dict:
    """A model as nested dicts, angle fields wrapped with a degree comment."""
    angle = _angle_fields(type(model))
    out = {}
    for name in type(model).model_fields:
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            out[name] = _model_table(value)
        elif name in angle and isinstance(value, float):
            unit = _ANGLE_UNIT.search(type(model).model_fields[name].description).group(1) or ""
            out[name] = _Commented(value, f"{value * DEG_PER_RAD:.10g} deg{unit}")
        else:
            out[name] = value
    return out


def _nominal_table(s: Scenario) -> dict:
    """The controller's model as its stated mismatch: the values that differ from the plant.

    Each is commented with the plant's value (what the controller would otherwise use).
    """
    plant, full = _model_table(s.plant), _model_table(s.nominal)
    diff = mismatch(_plain(full), _plain(plant))

    def mark(d: dict, f: dict, p: dict) -> dict:
        out = {}
        for key, value in d.items():
            if isinstance(value, dict) and isinstance(f.get(key), dict):
                out[key] = mark(value, f[key], p.get(key) if isinstance(p.get(key), dict)
                                else {})
                continue
            other = _plain(p.get(key))
            text = (p[key].comment if isinstance(p.get(key), _Commented)
                    else _toml_value(other) if other is not None else "not set")
            own = f.get(key)
            note = f"{own.comment}; " if isinstance(own, _Commented) else ""
            out[key] = _Commented(_plain(own), f"{note}differs from the plant: {text}")
        return out
    return mark(diff, full, plant)


def _scenario_table(s: Scenario) -> dict:
    """The resolved scenario as the nested table of its TOML file (nominal at top level).

    ``nominal`` holds only the stated mismatch (see :mod:`flexarm.io.design`).
    """
    d = {"name": s.name, "description": s.description, "preset": s.preset}
    d["plant"] = _model_table(s.plant)
    d["nominal"] = _nominal_table(s)
    d["controller"] = _controller_table(s.controller)
    d["sim"] = _model_table(s.sim)
    d["metrics"] = _model_table(s.metrics)
    return d


def _plain(table):
    if isinstance(table, dict):
        return {k: _plain(v) for k, v in table.items()}
    return table.value if isinstance(table, _Commented) else table


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # shortest repr: tomllib reads back the identical float
    if isinstance(value, str):
        import json

        return json.dumps(value, ensure_ascii=False)  # a valid TOML basic string
    raise TypeError(f"cannot write {type(value).__name__} {value!r} to TOML")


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


# --------------------------------------------------------------------------- --set
def _parse_literal(raw: str, item: str):
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.+-]*", raw):
            return raw  # a bare word is a string: --set preset=table1_si
        raise ParameterError(f"--set {item!r}: cannot read {raw!r} as a TOML value (numbers, "
                             "true/false, \"strings\", {inline = tables})") from None


def _set_path(data: dict, path: list[str], value, item: str) -> None:
    node = data
    for i, key in enumerate(path[:-1]):
        nxt = node.get(key)
        if nxt is None:
            nxt = node[key] = {}
        if not isinstance(nxt, dict):
            raise ParameterError(f"--set {item!r}: {'.'.join(path[: i + 1])} is a value, "
                                 "not a table")
        node = nxt
    leaf = path[-1]
    # an angle given in one unit replaces the same angle given in the other
    node.pop(leaf[: -len(_DEG)] if leaf.endswith(_DEG) else leaf + _DEG, None)
    node[leaf] = value


def _diff(a: dict, b: dict) -> dict:
    """Entries of ``a`` that differ from ``b`` (recursively)."""
    out = {}
    for key, value in a.items():
        other = b.get(key)
        if isinstance(value, dict) and isinstance(other, dict):
            sub = _diff(value, other)
            if sub:
                out[key] = sub
        elif value != other or key not in b:
            out[key] = copy.deepcopy(value)
    return out


def apply_overrides(s: Scenario, overrides: list[str] | tuple[str, ...], *,
                    carry_nominal: bool = True) -> Scenario:
    """A new scenario with ``key.path=value`` overrides (the CLI's ``--set``).

    Keys are written as in a scenario file (``plant.environment.contact_ratio``,
    ``controller.observer``, ``sim.duration``, ``nominal.motor.viscous_friction``; angles
    may take ``_deg``). The value is a TOML literal (``0.7``, ``false``, ``"abs"``,
    ``{kind = "constant", angle = 0.1}``); a bare word that is not valid TOML is taken as a
    string (``--set preset=table1_si``). See the module docstring for ``preset``.

    ``carry_nominal`` (the default, as a scenario file): a ``plant.`` key edits the design,
    the controller's model follows except where it states a mismatch. ``False`` (the
    studies, :func:`flexarm.io.design.perturb`): a ``plant.`` key changes the true plant
    only and the controller keeps its model. ``design.X`` sets both in either mode.
    """
    if isinstance(overrides, str):
        overrides = [overrides]
    parsed = []
    for item in overrides:
        key, sep, raw = item.partition("=")
        path = [p.strip() for p in key.strip().split(".")]
        if not sep or not all(path):
            raise ParameterError(f"--set {item!r}: expected key.path=value, e.g. "
                                 "plant.environment.contact_ratio=0.7")
        parsed.append((path, _parse_literal(raw.strip(), item), item))
    parsed = expand_design(parsed)
    data = _plain(_scenario_table(s))
    if not carry_nominal:  # keep the controller's whole model (its unread fields follow)
        data["nominal"] = drop_unread(_plain(_model_table(s.nominal)))
    new_presets = [v for p, v, _ in parsed if p == ["preset"]]
    if new_presets and new_presets[-1] != s.preset:
        old = _plain(_scenario_table(scenario_from_dict({"name": s.name, "preset": s.preset})))
        data = _diff(data, old)
        data["name"], data["description"] = s.name, s.description
    new_kinds = [v for p, v, _ in parsed if p == ["controller", "kind"]]
    if new_kinds and new_kinds[-1] != s.controller_kind:  # another controller: its defaults
        data["controller"] = {"kind": new_kinds[-1]}
    for path, value, item in parsed:
        _set_path(data, path, value, item)
    return scenario_from_dict(data, source="--set " + " ".join(repr(i) for _, _, i in parsed))


# --------------------------------------------------------------------------- run
def build(s: Scenario):
    """(plant, controller, settings) for :func:`flexarm.sim.engine.simulate`."""
    return s.plant, s.controller, s.sim


def run_scenario(s: Scenario, *, method: str = "compiled", raise_on_failure: bool = False):
    """Simulate a scenario; returns the :class:`~flexarm.sim.result.SimulationResult`."""
    from ..sim.cost import check_log_memory
    from ..sim.engine import simulate

    plant, controller, settings = build(s)
    check_log_memory(settings, controller)  # before anything is allocated
    return simulate(plant, controller, settings, method=method, raise_on_failure=raise_on_failure)


def scenario_metrics(s: Scenario, result):
    """:func:`flexarm.analysis.metrics.paper_metrics` with the scenario's windows."""
    from ..analysis.metrics import paper_metrics

    return paper_metrics(result, t_c=s.metrics.t_c, t_p=s.metrics.t_p, t_f=s.sim.duration)
