"""Parameter sweeps over scenario fields: a full grid, or one parameter at a time.

An axis is a key path as in ``flexarm run --set`` and a list of values::

    plant.link.tip_mass=0.02,0.04,0.06        TOML literals
    plant.motor.viscous_friction=-20%,0%,+20%  relative to the base scenario's value
    controller.observer=true,false
    plant.environment.stiffness=lin(5000,7000,5)   n values from a to b (numpy.linspace)

``grid`` runs every combination (the first axis varies slowest); ``oat`` (one at a
time) runs the base scenario, then each axis alone with the others at their base values.

A ``plant.`` axis perturbs the true plant and the controller keeps the base scenario's
model (the robustness question); ``nominal.`` changes the controller's model only and
``design.`` both together (:mod:`flexarm.io.design`).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import ParameterError
from ..io.perturber import perturb
from ..io.scenario import format_value
from ..params import DEG_PER_RAD
from .runner import StudyPlan, Variant

__all__ = ["MAX_RUNS", "Axis", "base_value", "parse_axis", "sweep_plan"]

#: the largest sweep (as Monte Carlo's samples): a bigger grid is refused before allocation
MAX_RUNS = 10_000_000
_LIN = re.compile(r"^\s*lin\(\s*([^,]+),\s*([^,]+),\s*(\d+)\s*\)\s*$")
_REL = re.compile(r"^\s*([+-]?\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)\s*%\s*$")


def base_value(scenario, key: str):
    """The value of ``key`` (a ``--set`` key path) in a resolved scenario.

    ``nominal.*`` is the controller's plant model, ``design.*`` the plant's value (a study
    sets it for the plant and the controller's model together); a ``_deg`` suffix gives
    degrees.
    """
    path = key.split(".")
    deg = path[-1].endswith("_deg")
    if deg:
        path[-1] = path[-1][: -len("_deg")]
    node: Any = scenario
    head, rest = path[0], path[1:]
    if head == "nominal":
        node = scenario.controller.nominal
    elif head == "design":
        node = scenario.plant
    elif head in ("plant", "controller", "sim", "metrics", "sensors", "initial"):
        node = getattr(scenario, head)
    else:
        raise ParameterError(f"{key}: unknown key (a key path starts with plant, nominal, "
                             "design, controller, sim, metrics, sensors or initial)")
    from pydantic import BaseModel

    for part in rest:
        if not isinstance(node, BaseModel) or part not in type(node).model_fields:
            raise ParameterError(f"{key}: unknown key {part!r}, check the spelling")
        node = getattr(node, part)
    if isinstance(node, BaseModel):
        raise ParameterError(f"{key}: is a table, not a value; name one of its fields")
    if deg:
        return float(node) * DEG_PER_RAD
    return node


def _split_top(text: str) -> list[str]:
    """Split on commas outside brackets, braces, parentheses and quotes."""
    out, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            cur.append(ch)
            if ch == quote:
                quote = ""
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur).strip())
    return [p for p in out if p]


def _literal(raw: str, where: str):
    import tomllib

    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.+-]*", raw):
            return raw
        raise ParameterError(f"{where}: cannot read {raw!r} as a value (a TOML literal, "
                             "N%, or lin(a,b,n))") from None


@dataclass(frozen=True)
class Axis:
    """One swept key and its values (absolute, resolved against the base scenario)."""

    key: str
    values: tuple


def parse_axis(text: str, base) -> Axis:
    """``key=v1,v2,…`` (see the module docstring) → :class:`Axis` with absolute values."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    where = f"--grid {text!r}"
    if not sep or not key or not raw.strip():
        raise ParameterError(f"{where}: expected key.path=v1,v2,… e.g. "
                             "plant.link.tip_mass=-50%,0%,+50%")
    b = base_value(base, key)
    m = _LIN.match(raw)
    values: list = []
    if m:
        a, c, n = _literal(m.group(1), where), _literal(m.group(2), where), int(m.group(3))
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (a, c)):
            raise ParameterError(f"{where}: lin(a, b, n) needs numbers, got {raw!r}")
        if not 1 <= n <= 100_000:
            raise ParameterError(f"{where}: lin(a, b, n) with n = {n}; valid range "
                                 "1 ≤ n ≤ 100000")
        values = [float(v) for v in np.linspace(float(a), float(c), n)]
    else:
        for item in _split_top(raw):
            r = _REL.match(item)
            if r:
                if isinstance(b, bool) or not isinstance(b, (int, float)):
                    raise ParameterError(f"{where}: {item} is relative, but {key} = {b!r} "
                                         "is not a number")
                values.append(float(b) * (1.0 + float(r.group(1)) / 100.0))
            else:
                values.append(_literal(item, where))
    if not values:
        raise ParameterError(f"{where}: no values")
    return Axis(key=key, values=tuple(values))


def sweep_plan(base, axes: list[Axis] | list[str], *, mode: Literal["grid", "oat"] = "grid",
               name: str | None = None, chunk_size: int | None = None,
               traces: bool = False, labels: bool = True) -> StudyPlan:
    """A :class:`~flexarm.studies.runner.StudyPlan` of a grid or one-at-a-time sweep.

    ``axes``: :class:`Axis` objects or their ``key=values`` texts. Every run records
    every axis's key (the base value where an axis is not varied). The keys are checked
    on the base scenario first, so a misspelt key fails before anything runs.
    """
    axes = [a if isinstance(a, Axis) else parse_axis(a, base) for a in axes]
    if not axes:
        raise ParameterError("sweep: no axes (give at least one --grid key=values)")
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise ParameterError(f"sweep: an axis is given twice: {keys}")
    if mode not in ("grid", "oat"):
        raise ParameterError(f"mode = {mode!r}: valid modes are 'grid', 'oat'")
    sizes = [len(a.values) for a in axes]
    n_runs = math.prod(sizes) if mode == "grid" else 1 + sum(sizes)
    if n_runs > MAX_RUNS:  # refused before anything is allocated
        how = " × ".join(map(str, sizes)) if mode == "grid" else \
            "1 + " + " + ".join(map(str, sizes))
        raise ParameterError(
            f"sweep: the {mode} has {n_runs:.3g} runs ({how}), more than the limit of "
            f"{MAX_RUNS} runs; give fewer values per axis, fewer axes, or --oat (one at a "
            "time)")

    bases = {a.key: base_value(base, a.key) for a in axes}
    # the keys are checked by setting each to its own base value (values are checked per run)
    perturb(base, [f"{k}={format_value(b)}" for k, b in bases.items()])
    combos: list[dict] = []
    if mode == "grid":
        for values in itertools.product(*(a.values for a in axes)):
            combos.append(dict(zip(keys, values, strict=True)))
    else:
        combos.append({})
        for a in axes:
            combos.extend({a.key: v} for v in a.values)
    variants = []
    for combo in combos:
        params = {k: combo.get(k, bases[k]) for k in keys}
        overrides = tuple(f"{k}={format_value(v)}" for k, v in combo.items())
        label = ", ".join(f"{k.split('.')[-1]}={_short(v)}" for k, v in combo.items()) \
            if labels else ""
        variants.append(Variant(overrides=overrides, params=params, label=label or "base"))
    config = {"mode": mode, "axes": [{"key": a.key, "values": list(a.values)} for a in axes]}
    return StudyPlan(kind="sweep", name=name or f"{base.name}-{mode}", base=base,
                     variants=tuple(variants), config=config, chunk_size=chunk_size,
                     traces=traces)


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)
