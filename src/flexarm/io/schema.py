"""What a resolved scenario is: the :class:`Scenario` model, its key paths and fields,
its controller by kind, and its tables (the shape of a scenario file)."""

from __future__ import annotations

import math
import re
import typing
from typing import Any, Literal

from pydantic import BaseModel, Field, field_validator, model_validator

from .._validation import Frozen
from ..control.apidsmc import APIDSMC
from ..control.base import CompiledController
from ..control.registry import controller_class, name_of
from ..errors import ParameterError
from ..params import (
    DEG_PER_RAD,
    InitialState,
    PlantParams,
    SensorParams,
    SimSettings,
)
from ..plant.lumped import free_shape_angle
from .design import mismatch


SCENARIO_PACKAGE = "flexarm.scenarios"

_DEG = "_deg"

#: a field takes a _deg suffix when its description's unit is one of these
_ANGLE_UNIT = re.compile(r"\[rad(/s²?)?\]")

class MetricWindows(Frozen):
    """Windows of the paper's criteria, eq. (54)."""

    t_c: float | Literal["contact"] = Field(
        3.0, description="end of the position window of e_p [s], or \"contact\": the first "
        "contact (the force window then starts at t_p or at the contact, whichever is later)")
    t_p: float = Field(4.5, ge=0, description="start of the force window of e_f [s]")

    @field_validator("t_c", mode="before")
    @classmethod
    def _time_or_contact(cls, value):
        if value == "contact":
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value < 0:
            raise ValueError('expected a time ≥ 0 [s] or "contact" (the first contact)')
        return float(value)

    @model_validator(mode="after")
    def _ordered(self):
        if self.t_c == "contact":
            return self
        if not self.t_p > self.t_c:
            raise ValueError(f"t_p = {self.t_p!r} must be > t_c = {self.t_c!r} "
                             "(the paper's t_p ∈ (t_c, t_f))")
        return self

def initial_contact_problem(plant, initial) -> str:
    """Why a scenario's initial state is not free, or "" when it is: a scenario starts in
    free motion, its point λl short of the surface (θc(0) < θe, the static shape of the
    link, eq. 14's θc = θm + λ(3 − λ)/2 · (θt − θm), both link models). A run that starts on
    or inside the surface has no first contact to time, no impact, and a force from a
    surface it was put into; ``flexarm.sim.engine.simulate`` still takes such a state."""
    import math

    lam = plant.environment.contact_ratio
    the = plant.environment.surface_angle
    # the model's own definition, its Python body (nothing compiled to validate a file)
    thc = free_shape_angle.py_func(initial.motor_angle, initial.tip_angle, lam)
    if thc < the:
        return ""
    deg = 180.0 / math.pi
    return (f"initial state: the point λl starts at θc(0) = {thc * deg:.4g}° (from "
            f"initial.motor_angle = {initial.motor_angle:.4g} rad, initial.tip_angle = "
            f"{initial.tip_angle:.4g} rad), on or past the surface at "
            f"plant.environment.surface_angle = {the * deg:.4g}°: a scenario starts in free "
            "motion, valid range θc(0) < θe (lower the initial angles or raise the surface)")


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
    sensors: SensorParams = Field(default_factory=SensorParams, description="what the "
                                  "controller measures (default ideal, as in the paper)")
    initial: InitialState = Field(default_factory=InitialState, description="the plant's "
                                  "initial state (default at rest at zero)")

    @model_validator(mode="after")
    def _windows_inside_run(self):
        if not self.metrics.t_p < self.sim.duration:
            raise ValueError(f"metrics.t_p = {self.metrics.t_p!r} must be < sim.duration = "
                             f"{self.sim.duration!r} (t_p ∈ (t_c, t_f))")
        return self

    @model_validator(mode="after")
    def _starts_free(self):
        problem = initial_contact_problem(self.plant, self.initial)
        if problem:
            raise ValueError(problem)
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
    "sim": SimSettings, "metrics": MetricWindows, "sensors": SensorParams,
    "initial": InitialState,
}

_TOP_SCALARS = ("name", "description", "preset")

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

#: the controller of a scenario whose [controller] table names no kind
DEFAULT_CONTROLLER = "apidsmc"

def _controller_cls(table: dict):
    """The controller class a ``[controller]`` table names (``kind``, default apidsmc)."""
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

def _controller_table(controller) -> dict:
    """The controller's fields as a scenario table, ``kind`` first (its model omitted)."""
    body = (_model_table(controller) if isinstance(controller, BaseModel)
            else {k: v for k, v in vars(controller).items() if not k.startswith("_")})
    body.pop("nominal", None)
    return {"kind": name_of(type(controller)), **body}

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
    d["sensors"] = _model_table(s.sensors)
    d["initial"] = _model_table(s.initial)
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
