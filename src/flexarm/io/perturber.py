"""Many perturbations of one base scenario, cheaply: :func:`perturb`
specialised for a study's samples.

The generic :func:`perturb` writes the base scenario to its table, sets
the keys and validates the whole scenario again (the controller and its model included),
about 1.5 ms a sample. A study perturbs one base thousands of times, almost always by
numbers on the true plant's fields (``plant.motor.inertia=…``). For those,
:class:`Perturber` writes the base once, validates only the sections it changes (each
field against its range, then the plant's own checks) and keeps every other part of the
scenario — the controller and its model, sampling, windows — as the generic path built
them for the base. Anything else (``design.``/``nominal.``/``controller.``/``sim.`` keys,
angles in degrees, non-numbers, the fields the controller's model follows from the plant)
and every invalid sample go through the generic path, so an error reads exactly as there.
``tests/io/test_perturber.py`` pins the two paths to each other bit for bit.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from .._validation import Frozen
from ..errors import ParameterError
from ..params import PlantParams
from .schema import initial_contact_problem
from .design import UNREAD_NOMINAL
from .scenario import apply_overrides

__all__ = ["Perturber", "perturb"]


def perturb(s, overrides):
    """``s`` with ``overrides`` applied as a study does: ``plant.`` keys change the true plant
    only, the controller keeps its model (``design.`` keys change both).

    A study perturbing one base many times uses :class:`Perturber`, this function
    specialised for plant numbers (pinned to it bit for bit)."""
    return apply_overrides(s, list(overrides), carry_nominal=False)


def _float_field(cls: type[Frozen], name: str) -> bool:
    field = cls.model_fields.get(name)
    return field is not None and field.annotation is float


#: plant sections (``plant.<section>.<field>``) the fast path may change, by class
_SECTIONS: dict[str, type[Frozen]] = {
    name: field.annotation for name, field in PlantParams.model_fields.items()
    if isinstance(field.annotation, type) and issubclass(field.annotation, Frozen)
}


#: a TOML float without underscores (what a study writes, ``format_value``): tomllib reads it
#: with ``float()``, so the same text gives the same float here
_TOML_FLOAT = re.compile(r"[+-]?(?:0|[1-9][0-9]*)(?:\.[0-9]+(?:[eE][+-]?[0-9]+)?|[eE][+-]?[0-9]+)")


def _float_literal(raw: str, item: str):
    """The value of ``raw`` as :func:`flexarm.io.resolve._parse_literal` reads it (a float
    without parsing a TOML document when the text is a plain decimal float)."""
    if _TOML_FLOAT.fullmatch(raw):
        return float(raw)
    from .resolve import _parse_literal

    return _parse_literal(raw, item)


class Perturber:
    """``perturber(overrides)`` is ``perturb(base, overrides)``, fast for plant numbers.

    Build one per base scenario and call it for each sample of a study.
    """

    def __init__(self, base):
        self.base = base
        self._template = None  # perturb(base, []): the base as the generic path rebuilds it
        self._sections: dict[str, dict] = {}

    def __call__(self, overrides: Sequence[str]):
        updates = self._plant_numbers(overrides)
        if updates is None:
            return perturb(self.base, overrides)
        if self._template is None:
            self._template = perturb(self.base, [])
            self._sections = {name: getattr(self._template.plant, name).model_dump()
                              for name in _SECTIONS}
        plant = self._template.plant
        try:
            parts = {name: getattr(plant, name) for name in PlantParams.model_fields}
            for section, fields in updates.items():
                parts[section] = _SECTIONS[section](**{**self._sections[section], **fields})
            new_plant = PlantParams(**parts)
            if initial_contact_problem(new_plant, self._template.initial):
                raise ValueError("starts in contact")  # Scenario's own check, below
        except (ParameterError, ValueError):
            return perturb(self.base, overrides)  # the generic path's error message
        return self._template.model_copy(update={"plant": new_plant})

    @staticmethod
    def _plant_numbers(overrides: Sequence[str]) -> dict[str, dict[str, float]] | None:
        """``{section: {field: value}}`` when every override sets a number on a float field
        of a plant section that the controller's model does not follow; else None."""
        if isinstance(overrides, str):
            return None
        updates: dict[str, dict[str, float]] = {}
        for item in overrides:
            key, sep, raw = item.partition("=")
            path = [p.strip() for p in key.strip().split(".")]
            if not sep or len(path) != 3 or path[0] != "plant":
                return None
            section, name = path[1], path[2]
            if section not in _SECTIONS or (section, name) in UNREAD_NOMINAL \
                    or not _float_field(_SECTIONS[section], name):
                return None
            try:
                value = _float_literal(raw.strip(), item)
            except ParameterError:
                return None
            if type(value) is not float:
                return None
            updates.setdefault(section, {})[name] = value
        return updates
