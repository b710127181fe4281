"""Domain randomisation: which parameters an environment draws per episode, their valid
ranges, and the drawing.

Two forms, both in ``randomize={...}`` and in ``reset(options={...})`` (which overrides
them key by key for one episode):

**Named ranges** (:data:`PARAMETERS`): a key naming one plant parameter and how a drawn
number changes it, with a ``(low, high)`` pair drawn uniformly (add a parameter by adding
an entry).

**The scenario's own key paths** (:func:`check_distributions`): any numeric key of the
scenario under ``plant.``, ``design.``, ``initial.``, ``sensors.`` or ``controller.``, as
``flexarm run --set`` spells it, with a ``flexarm mc --dist`` specification parsed by the
very same code (:func:`flexarm.studies.montecarlo.parse_distribution`)::

    {"plant.link.tip_mass": "rel(10%)", "plant.environment.contact_ratio": "uniform(0.6, 0.9)",
     "initial.motor_angle_deg": "normal(0, 0.5)"}

``rel(p%)`` and ``relnormal(p%)`` are relative to the scenario's own value, so the
scenario sets the centre of every range; the drawn scenario is built as a Monte Carlo
sample is (:class:`flexarm.io.perturber.Perturber`: a ``plant.`` key changes the true
plant, the controller keeps its model), and a draw the scenario refuses (a negative mass
of a wide normal) is a :class:`~flexarm.errors.ParameterError` naming the key and the
value. Which parts of the drawn scenario an episode takes: the plant, the initial state,
the sensors and the controller's F_d and θd; the sample time and the length stay the
environment's.

Every episode draws, with the environment's seeded generator, arm after arm: the key paths
in the order given, then the named ranges in the order of :data:`PARAMETERS` (applied to
the drawn plant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..control.trajectory import PaperTrajectory, trajectory
from ..errors import ParameterError
from ..io.perturber import Perturber
from ..plant.lumped import free_shape_angle
from ..studies.montecarlo import Distribution, parse_distribution
from ..studies.sweep import base_value, format_value


@dataclass(frozen=True)
class Value:
    """The parameter takes the drawn value itself, within the open interval (low, high)."""

    section: str
    field: str
    low: float
    high: float
    unit: str = ""

    def valid(self, scenario, t_f):
        return self.low, self.high

    def apply(self, value, drawn):
        return drawn


@dataclass(frozen=True)
class Relative:
    """The parameter is scaled by (1 + drawn): a relative change, drawn > −1."""

    section: str
    field: str
    unit: ClassVar[str] = " (relative change)"

    def valid(self, scenario, t_f):
        return -1.0, math.inf

    def apply(self, value, drawn):
        return value * (1.0 + drawn)


@dataclass(frozen=True)
class SurfaceDegrees:
    """The surface angle θe, drawn in degrees, between the arm's start θc(0) and the
    reference's largest angle over the scenario's run (or the episode, if longer): the arm
    starts free and the reference reaches the surface."""

    section: str = "environment"
    field: str = "surface_angle"
    unit: ClassVar[str] = "°"

    def valid(self, scenario, t_f):
        ini, lam = scenario.initial, scenario.plant.environment.contact_ratio
        start = free_shape_angle.py_func(ini.motor_angle, ini.tip_angle, lam)
        traj = reference_vector(scenario)
        times = np.linspace(0.0, max(t_f, scenario.sim.duration), 401)
        reach = max(trajectory(traj, t)[0] for t in times)
        return math.degrees(start), math.degrees(reach)

    def apply(self, value, drawn):
        return math.radians(drawn)


#: the parameters a range can be given for, in drawing order
PARAMETERS = {
    "contact_ratio": Value("environment", "contact_ratio", 0.0, 1.0),
    "surface_angle_deg": SurfaceDegrees(),
    "tip_mass_rel": Relative("link", "tip_mass"),
    "stiffness_rel": Relative("link", "stiffness"),
    "inertia_rel": Relative("motor", "inertia"),
    "viscous_friction_rel": Relative("motor", "viscous_friction"),
    "coulomb_torque_rel": Relative("friction", "coulomb_torque"),
    "surface_stiffness_rel": Relative("environment", "stiffness"),
}


def reference_vector(scenario) -> np.ndarray:
    """θd's trajectory vector: the scenario controller's (the paper's eq. 56 by default)."""
    traj = getattr(scenario.controller, "trajectory", None) or PaperTrajectory()
    return np.ascontiguousarray(traj.vector(), dtype=float)


def check_ranges(ranges, scenario, t_f: float, source: str) -> dict[str, tuple[float, float]]:
    """The ranges as ``{key: (low, high)}`` floats, or a ParameterError naming the key, the
    value and the valid range. ``source`` says where they came from (an argument, a reset
    option) for the message."""
    if ranges is None:
        return {}
    if not isinstance(ranges, dict):
        raise ParameterError(f"{source} = {ranges!r}: give a dict of (low, high) ranges; valid "
                             f"keys are {list(PARAMETERS)}")
    bad = sorted(k for k in set(ranges) - set(PARAMETERS) if not _is_path(k))
    if bad:
        raise ParameterError(f"{source} keys {bad}: valid keys are {list(PARAMETERS)}, each "
                             "a (low, high) range, or a scenario key path "
                             f"({', '.join(p + '.…' for p in DIST_SECTIONS)}) with a --dist "
                             "specification")
    out = {}
    for key in PARAMETERS:
        if key not in ranges:
            continue
        value = ranges[key]
        lo_ok, hi_ok = PARAMETERS[key].valid(scenario, t_f)
        rule = (f"valid range {lo_ok:.6g} < low ≤ high"
                + (f" ≤ {hi_ok:.6g}" if key == "surface_angle_deg" else
                   f" < {hi_ok:.6g}" if math.isfinite(hi_ok) else "")
                + PARAMETERS[key].unit)
        pair = _pair(value)
        if pair is None:
            raise ParameterError(f"{source}[{key!r}] = {value!r}: need a (low, high) pair of "
                                 f"finite numbers; {rule}")
        lo, hi = pair
        upper_ok = hi <= hi_ok if key == "surface_angle_deg" else hi < hi_ok
        if not (lo_ok < lo <= hi and upper_ok):
            raise ParameterError(f"{source}[{key!r}] = {value!r}: {rule}")
        out[key] = (lo, hi)
    return out


#: the sections of a scenario whose numeric keys a distribution may draw
DIST_SECTIONS = ("plant", "design", "initial", "sensors", "controller")


def _is_path(key) -> bool:
    return isinstance(key, str) and key.split(".", 1)[0] in DIST_SECTIONS and "." in key


def check_distributions(ranges, scenario, source: str) -> dict[str, Distribution]:
    """The scenario key paths of ``ranges`` (module docstring) as ``{key: Distribution}``,
    in the order given, each checked: a ``--dist`` specification (``uniform(a, b)``,
    ``normal(mean, std)``, ``rel(p%)``, ``relnormal(p%)``) of a numeric key the scenario
    has; else a ParameterError naming the key, the value and what is valid."""
    out: dict[str, Distribution] = {}
    for key, value in (ranges or {}).items():
        if not _is_path(key):
            continue
        if not isinstance(value, str):
            raise ParameterError(f"{source}[{key!r}] = {value!r}: a scenario key path takes a "
                                 "--dist specification: 'uniform(a, b)', 'normal(mean, std)', "
                                 "'rel(p%)' or 'relnormal(p%)'")
        dist = parse_distribution(f"{key}={value}")
        base = base_value(scenario, key)
        if isinstance(base, bool) or not isinstance(base, (int, float)):
            raise ParameterError(f"{source}[{key!r}] = {value!r}: the scenario's value "
                                 f"{base!r} is not a number (valid: a numeric key)")
        out[key] = dist
    return out


class ScenarioDraws:
    """Draws of scenario key paths: ``draws(rng)`` is the scenario with every distribution
    drawn once (the base scenario itself when there are none)."""

    def __init__(self, scenario, dists: dict[str, Distribution]):
        self.scenario = scenario
        self.dists = dists
        self.bases = {key: base_value(scenario, key) for key in dists}
        self._perturb = Perturber(scenario) if dists else None

    def __call__(self, rng: np.random.Generator):
        if not self.dists:
            return self.scenario
        overrides = [f"{key}={format_value(d.draw(rng, self.bases[key]))}"
                     for key, d in self.dists.items()]
        try:
            return self._perturb(overrides)
        except ParameterError as exc:
            raise ParameterError(f"randomisation draw {overrides}: {exc}") from None


def _pair(value):
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
        return None
    if len(value) != 2:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        return None
    if isinstance(value[0], bool) or isinstance(value[1], bool):
        return None
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else None


def draw_plant(base, ranges: dict, rng: np.random.Generator):
    """A plant like ``base`` with each ranged parameter drawn (a validated PlantParams)."""
    if not ranges:
        return base
    sections: dict[str, dict] = {}
    for key, entry in PARAMETERS.items():
        if key not in ranges:
            continue
        lo, hi = ranges[key]
        drawn = float(rng.uniform(lo, hi))
        table = sections.setdefault(entry.section, getattr(base, entry.section).model_dump())
        table[entry.field] = entry.apply(table[entry.field], drawn)
    return base.replace(**sections)
