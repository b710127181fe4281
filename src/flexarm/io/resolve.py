"""Scenario resolution: a sparse table (a parsed file, ``--set`` overrides) → a validated
:class:`~flexarm.io.schema.Scenario`, every problem named with its key path, value, range
and line. No file I/O here (:mod:`flexarm.io.scenario` reads and writes files)."""

from __future__ import annotations

import copy
import math
import re
import tomllib
from typing import Any

from pydantic import BaseModel, ValidationError

from .._validation import _HINTS
from ..control.registry import controller_class
from ..control.task import ForceTask
from ..errors import ParameterError
from ..params import (
    DEG_PER_RAD,
    PRESETS,
    PlantParams,
    plant_preset,
)
from .design import drop_unread, expand_design, unread_problems

from .schema import (
    Scenario,
    _DEG,
    _SECTIONS,
    _TOP_SCALARS,
    _TRAJECTORY_TAGS,
    _angle_fields,
    _controller_cls,
    _field_at,
    _has_model,
    _model_classes,
    _model_table,
    _plain,
    _range_text,
    _scenario_table,
)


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
        # a key with a line break or other control character is shown quoted (one line)
        where = ".".join(p if p.isprintable() else repr(p) for p in user_loc) if user_loc \
            else "scenario"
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
        if kind == "value_error" and extra.startswith("expected "):
            extra = ""  # the type was right: the field's own check said what is valid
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
    ctrl_in = conv.get("controller", {})
    if not isinstance(ctrl_in, dict):
        fail([f"controller = {ctrl_in!r}: must be a table ([controller] with kind and fields)"])
    ctrl_in = dict(ctrl_in)
    ctrl_cls = _controller_cls(ctrl_in)
    ctrl_in.pop("kind", None)
    controller = _deep_merge(ctrl_cls.preset_defaults(preset), ctrl_in)
    design = _deep_merge(plant if isinstance(plant, dict) else base_plant,
                         drop_unread(nominal_over))
    if isinstance(controller, dict) and _has_model(ctrl_cls):
        narrow = getattr(ctrl_cls, "design_model", None)  # the controller's model of it
        controller["nominal"] = (narrow(design, nominal_over if isinstance(nominal_over, dict)
                                        else {}) if narrow is not None else design)
    full = {k: v for k, v in conv.items() if k not in _SECTIONS}  # unknown keys reach pydantic
    full.setdefault("name", default_name if default_name is not None else "")
    full["preset"] = preset
    full["plant"] = plant
    full["controller"] = controller
    full["sim"] = conv.get("sim", {})
    full["metrics"] = conv.get("metrics", {})
    full["sensors"] = conv.get("sensors", {})
    full["initial"] = conv.get("initial", {})
    if full["name"] == "" and default_name is None:
        problems.append("name: required key is missing (a short name such as 'paper-08')")
        fail(problems)
    errors: list[dict] = []
    full["controller"] = _build_controller(ctrl_cls, controller, design, errors)
    scenario = _validate_tree(Scenario, full, (), errors)
    if errors:
        scenario = None
    if scenario is None:
        fail(_without_echoes(_format_errors(errors, deg_paths), nominal_over)
             or ["invalid scenario"])
    return scenario


def _task_of(s, kind) -> dict:
    """The task the scenario sets (F_d, θd(t): ``flexarm.control.task.ForceTask``'s fields),
    for the controller ``kind`` that replaces its own: the fields that controller has too.
    Switching the controller keeps the task; everything else takes the new one's defaults."""
    if not isinstance(kind, str):  # not a name: scenario_from_dict says so
        return {}
    try:
        fields = getattr(controller_class(kind), "model_fields", {})
    except ParameterError:  # an unknown kind: scenario_from_dict names it
        return {}
    table = _plain(_scenario_table(s)).get("controller", {})
    return {k: table[k] for k in ForceTask.model_fields if k in fields and k in table}


def _without_echoes(problems: list[str], nominal_over: dict) -> list[str]:
    """One message per mistake: a [plant] key the controller's model follows is also in
    the model; its error there (``nominal.link.tipmass``) echoes the one the user wrote
    (``plant.link.tipmass``) and is dropped, unless [nominal] set that key itself."""
    def written_in_nominal(path: list[str]) -> bool:
        node = nominal_over
        for part in path:
            if not isinstance(node, dict) or part not in node:
                return False
            node = node[part]
        return True

    heads = {p.split(":", 1)[0].split(" = ", 1)[0] for p in problems}
    out = []
    for p in problems:
        head = p.split(":", 1)[0].split(" = ", 1)[0]
        rest = head.removeprefix("nominal.")
        if (head.startswith("nominal.") and f"plant.{rest}" in heads
                and not written_in_nominal(rest.split("."))):
            continue
        out.append(p)
    return out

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

def _refuse_both_units(parsed: list) -> None:
    """``--set X=…`` together with ``--set X_deg=…`` is refused, as both keys in a file are."""
    seen: dict[tuple[str, ...], tuple[str, str]] = {}
    for path, _, item in parsed:
        leaf = path[-1]
        base = leaf[: -len(_DEG)] if leaf.endswith(_DEG) else leaf
        key = (*path[:-1], base)
        other = seen.get(key)
        if other is not None and other[0] != leaf:
            where = ".".join(path[:-1])
            raise ParameterError(
                f"--set {other[1]!r} and --set {item!r}: give either {where}.{base} [rad] or "
                f"{where}.{base}{_DEG} [deg], not both")
        seen.setdefault(key, (leaf, item))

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
    studies, :func:`flexarm.io.perturber.perturb`): a ``plant.`` key changes the true plant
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
    _refuse_both_units(parsed)  # after design.X became plant.X and nominal.X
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
        data["controller"] = {"kind": new_kinds[-1], **_task_of(s, new_kinds[-1])}
    for path, value, item in parsed:
        _set_path(data, path, value, item)
    return scenario_from_dict(data, source="--set " + " ".join(repr(i) for _, _, i in parsed))
