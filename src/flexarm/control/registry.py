"""Controllers by name: the built-in ones and those of other packages (entry points).

A package registers a controller class (a :class:`~flexarm.control.base.CompiledController`,
or any class whose instances have ``step(k, t, y)``) under the entry-point group
``flexarm.controllers``::

    [project.entry-points."flexarm.controllers"]
    my-pd = "my_package.control:MyPD"

after which ``controller_class("my-pd")`` returns it.
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import entry_points

from ..errors import ParameterError

GROUP = "flexarm.controllers"

#: the controllers flexarm ships: name → "module:class"
BUILTIN = {
    "apidsmc": "flexarm.control.apidsmc:APIDSMC",
    "apidsmc-no-do": "flexarm.control.apidsmc_variants:APIDSMCNoDO",
    "apidsmc-fixed": "flexarm.control.apidsmc_variants:APIDSMCFixed",
    "rigid-impedance": "flexarm.control.rigid_impedance:RigidImpedance",
    "explicit-force": "flexarm.control.explicit_force:ExplicitForce",
    "pd": "flexarm.control.pd:PDController",
    "hold": "flexarm.control.pd:HoldVoltage",
    "tick": "flexarm.control.pd:TickRamp",
}


def _load(target: str):
    module, _, name = target.partition(":")
    return getattr(import_module(module), name)


def available() -> dict[str, str]:
    """Every controller name → where it comes from ("module:class")."""
    found = dict(BUILTIN)
    for ep in entry_points(group=GROUP):
        found.setdefault(ep.name, ep.value)
    return found


def name_of(cls) -> str:
    """The registered name of a controller class (the first, if it has several).

    A built-in class is named without scanning the installed packages' entry points (the
    scan costs ≈ 10 ms, and a Monte Carlo names its controller once per sample); the
    built-in names come first in :func:`available` anyway, so the answer is the same."""
    target = f"{cls.__module__}:{cls.__qualname__}"
    for name, where in BUILTIN.items():
        if where == target:
            return name
    for name, where in available().items():
        if where == target:
            return name
    raise ParameterError(f"controller class {target} is not registered: add it to the "
                         f"entry-point group {GROUP!r} to use it in scenario files")


def controller_class(name: str):
    """The controller class registered as ``name``."""
    if name in BUILTIN:
        return _load(BUILTIN[name])
    for ep in entry_points(group=GROUP):
        if ep.name == name:
            return ep.load()
    raise ParameterError(f"controller kind = {name!r}: valid controllers are "
                         f"{sorted(available())} (others register through the entry-point "
                         f"group {GROUP!r})")
