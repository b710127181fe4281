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

import numpy as np

from .._validation import Frozen
from ..errors import ParameterError
from ..params import PlantParams
from ..plant.layout import COMMON_SLOTS
from ..plant.model import model_named, plant_vector
from .resolve import _parse_literal
from .schema import initial_contact_problem
from .design import UNREAD_NOMINAL
from .scenario import apply_overrides

__all__ = ["Perturber", "perturb", "plant_fields"]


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
        self._prepare()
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

    def _prepare(self):
        if self._template is None:
            self._template = perturb(self.base, [])
            self._sections = {name: getattr(self._template.plant, name).model_dump()
                              for name in _SECTIONS}

    def plant_rows(self, fields: Sequence[tuple[str, str]], values: np.ndarray):
        """:meth:`__call__` of many samples that set the same plant numbers: sample i sets
        field ``fields[j]`` (section, name: :func:`plant_fields`) to ``values[i, j]``.

        Returns the scenarios, None for a sample the fast path does not take (an invalid
        value: :meth:`__call__` of its overrides says why), and their plant vectors
        (:func:`flexarm.plant.model.plant_vector`, rows of None samples unset) — the base's
        vector with the changed sections' common slots (:data:`~flexarm.plant.layout.COMMON_SLOTS`)
        written and the model's derived slots made again (its ``with_derived``), which is
        how a link model's ``plant_array`` builds a vector; checked against ``plant_array``
        on the first sample, the vectors are None (made one by one) when a model builds
        them otherwise or a changed section is not of the common slots.
        """
        self._prepare()
        template = self._template
        plant = template.plant
        values = np.asarray(values, dtype=np.float64)
        by_section: dict[str, list[tuple[int, str]]] = {}
        for j, (section, name) in enumerate(fields):
            by_section.setdefault(section, []).append((j, name))
        base_parts = {name: getattr(plant, name) for name in PlantParams.model_fields}
        scenarios: list = []
        rows = values.tolist()  # Python floats, as the generic path reads them
        for row in rows:
            try:
                parts = dict(base_parts)
                for section, names in by_section.items():
                    parts[section] = _SECTIONS[section](
                        **{**self._sections[section], **{name: row[j] for j, name in names}})
                new_plant = PlantParams(**parts)
                if initial_contact_problem(new_plant, template.initial):
                    raise ValueError("starts in contact")
            except (ParameterError, ValueError):
                scenarios.append(None)
                continue
            scenarios.append(template.model_copy(update={"plant": new_plant}))
        slots = [(slot, section, name, codes[0] if codes else None)
                 for slot, section, name, *codes in COMMON_SLOTS if section in by_section]
        common = {section for _, section, _, *_ in COMMON_SLOTS}
        first = next((s for s in scenarios if s is not None), None)
        if first is None or not set(by_section) <= common:
            return scenarios, None
        model = model_named(plant.link_model)
        base_vector = plant_vector(plant)
        P = np.repeat(base_vector[None, :], len(rows), axis=0)
        for i, s in enumerate(scenarios):
            if s is None:
                continue
            p = P[i].copy()
            for slot, section, name, codes in slots:
                value = getattr(getattr(s.plant, section), name)
                p[slot] = codes[value] if codes is not None else value
            P[i] = model.with_derived(p)
        i0 = next(i for i, s in enumerate(scenarios) if s is not None)
        if P[i0].tobytes() != plant_vector(first.plant).tobytes():
            return scenarios, None
        return scenarios, P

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


def plant_fields(keys: Sequence[str]) -> tuple[tuple[str, str], ...] | None:
    """(section, field) of each key when every key (``plant.<section>.<field>``) sets a
    float field of a plant section that the controller's model does not follow — what
    :meth:`Perturber.plant_rows` takes — else None."""
    out = []
    for key in keys:
        path = [p.strip() for p in key.strip().split(".")]
        if len(path) != 3 or path[0] != "plant":
            return None
        section, name = path[1], path[2]
        if section not in _SECTIONS or (section, name) in UNREAD_NOMINAL \
                or not _float_field(_SECTIONS[section], name):
            return None
        out.append((section, name))
    return tuple(out) if len(set(out)) == len(out) else None
