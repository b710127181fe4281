"""One meaning for the controller's model: the design, the true plant, a stated mismatch.

A scenario is a *design*: its ``[plant]`` tables are the arm, and the controller's model
(``controller.nominal``, which the controller and the fictitious arm of Block III believe
in) is that same plant, **except** the values that ``[nominal]`` names on purpose — a
stated mismatch. Editing a scenario (its file, or ``flexarm run --set``) therefore changes
the plant and the controller's model together; a ``[nominal]`` value stays as stated.

Studies ask the robustness question instead: ``flexarm sweep`` and ``flexarm mc`` perturb
the *true plant* around the base scenario's design and keep the controller's model, unless
a key is given for both. The key prefixes, everywhere (files, ``--set``, ``--grid``,
``--dist``):

========== ============================================== ==================================
prefix     ``run``/``show``/``--set``/files                ``sweep``/``mc`` axes and samples
========== ============================================== ==================================
plant.     the design: plant and controller's model        the true plant only
nominal.   the controller's model only (a mismatch)        the controller's model only
design.    plant and controller's model together           plant and controller's model
========== ============================================== ==================================

Fields of the plant that the controller never reads are not part of its model: the
contact ratio λ (the controller estimates λ̂, Block III) always equals the plant's, and a
``nominal.environment.contact_ratio`` that differs from it is refused.
"""

from __future__ import annotations

import copy
from typing import Any

from ..errors import ParameterError

__all__ = [
    "DESIGN",
    "UNREAD_NOMINAL",
    "controller_model",
    "drop_unread",
    "expand_design",
    "mismatch",
    "nominal_differences",
    "unread_problems",
]

#: the key prefix that sets the plant and the controller's model together
DESIGN = "design"

#: nominal fields the controller never reads (always the plant's), and why
UNREAD_NOMINAL: dict[tuple[str, ...], str] = {
    ("environment", "contact_ratio"): (
        "the controller never reads the nominal contact ratio (it estimates λ̂ from the "
        "coupling torque, Block III); set plant.environment.contact_ratio (the true λ) or "
        "controller.initial_contact_ratio (λ̂(0))"),
}


def _get(table: Any, path: tuple[str, ...]):
    for key in path:
        if not isinstance(table, dict) or key not in table:
            return None, False
        table = table[key]
    return table, True


def _pop(table: dict, path: tuple[str, ...]) -> None:
    node = table
    for key in path[:-1]:
        node = node.get(key) if isinstance(node, dict) else None
        if node is None:
            return
    if isinstance(node, dict):
        node.pop(path[-1], None)


def unread_problems(nominal_over: Any, plant: Any) -> list[str]:
    """Problems of a ``[nominal]`` table naming a field the controller never reads.

    Naming it with the plant's value (a resolved file written by an older ``show``) is
    accepted; a different value would be a mismatch that changes nothing, so it is refused.
    """
    problems = []
    for path, why in UNREAD_NOMINAL.items():
        value, given = _get(nominal_over, path)
        if not given:
            value, given = _get(nominal_over, (*path[:-1], path[-1] + "_deg"))
        if not given:
            continue
        plant_value, _ = _get(plant, path)
        if value != plant_value:
            problems.append(f"nominal.{'.'.join(path)} = {value!r}: {why}")
    return problems


def drop_unread(nominal_over: Any) -> Any:
    """``nominal_over`` without the fields the controller never reads (they follow the plant)."""
    if not isinstance(nominal_over, dict):
        return nominal_over
    out = copy.deepcopy(nominal_over)
    for path in UNREAD_NOMINAL:
        _pop(out, path)
        _pop(out, (*path[:-1], path[-1] + "_deg"))
    return out


def mismatch(nominal: dict, plant: dict) -> dict:
    """The entries of a (plain) nominal table that differ from the plant's, minus unread ones."""
    out: dict = {}
    for key, value in nominal.items():
        other = plant.get(key) if isinstance(plant, dict) else None
        if isinstance(value, dict) and isinstance(other, dict):
            sub = mismatch(value, other)
            if sub:
                out[key] = sub
        elif value != other or key not in plant:
            out[key] = copy.deepcopy(value)
    return drop_unread(out)


def expand_design(parsed: list[tuple[list[str], Any, str]]) -> list[tuple[list[str], Any, str]]:
    """``design.X=v`` → ``plant.X=v`` and ``nominal.X=v`` (other overrides unchanged)."""
    out = []
    for path, value, item in parsed:
        if path and path[0] == DESIGN:
            if len(path) < 2:
                raise ParameterError(f"--set {item!r}: design.X needs a plant key, e.g. "
                                     "design.environment.surface_angle_deg=20")
            out.append((["plant", *path[1:]], value, item))
            if tuple(path[1:]) not in UNREAD_NOMINAL and \
                    (*path[1:-1], path[-1].removesuffix("_deg")) not in UNREAD_NOMINAL:
                out.append((["nominal", *path[1:]], copy.deepcopy(value), item))
        else:
            out.append((path, value, item))
    return out


def nominal_differences(s) -> list[str]:
    """``nominal.key = value (plant: value)`` for every value of the controller's model that
    differs from the plant (empty: the controller's model is the plant)."""
    n, p = s.controller.nominal.model_dump(), s.plant.model_dump()

    def walk(d: dict, prefix: str) -> list[str]:
        out = []
        for key, value in d.items():
            if isinstance(value, dict):
                out += walk(value, f"{prefix}{key}.")
                continue
            plant_value, _ = _get(p, tuple(f"{prefix}{key}".split(".")))
            out.append(f"nominal.{prefix}{key} = {value!r} (plant: {plant_value!r})")
        return out
    return walk(mismatch(n, p), "")


def controller_model(base) -> dict:
    """What a study's controller believes in, for its summary (JSON-able)."""
    diffs = nominal_differences(base)
    return {
        "model": "the base scenario's design, kept in every run (plant.* keys perturb the "
                 "true plant only; design.* change both; nominal.* the controller's model)",
        "base_scenario": base.name,
        "mismatch": diffs or "none: the base scenario's controller model is its plant",
    }
