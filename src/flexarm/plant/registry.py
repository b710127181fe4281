"""Link models by name: the built-in ones and those of other packages (entry points).

A link model is a module with the hooks of :mod:`flexarm.plant.model`'s interface. A
package registers one under the entry-point group ``flexarm.link_models``, the value being
the module's import name::

    [project.entry-points."flexarm.link_models"]
    my-rigid = "my_package.rigid_link"

after which ``PlantParams(link_model="my-rigid", …)``, a scenario's
``plant.link_model = "my-rigid"`` and every path of the engine run it, with no edit of
flexarm (``tests/extension/`` holds such a model).

The built-in models are the table :data:`BUILTIN`, as the built-in controllers are
(:mod:`flexarm.control.registry`): they are found without scanning the installed
packages' entry points (a scan costs ≈ 10 ms, and the plant vector of every run is routed
to its module), and in a source tree whose installed metadata is older than its code.

Kind codes. Each model declares ``KIND``, the number it writes into the plant vector's
kind slot (:data:`flexarm.plant.layout.P_KIND`); :func:`model_of_kind` routes a vector back
to its module by it. Codes 0–99 are flexarm's — the built-ins keep theirs (lumped 0,
integrator 1, beam 2), so every plant vector and every number stays as it was; a model of
another package declares its own code ≥ 100 (pick one at random: it only has to differ
from the other installed models'). When a registered model is first loaded, every
registered model is loaded and checked: ``NAME`` equals the registered name, ``KIND`` is
an integer (≥ 100 outside flexarm) and no two models share a code; a breach is a
:class:`~flexarm.errors.ParameterError` naming the models, their modules and the codes.
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import entry_points
from types import ModuleType

from ..errors import ParameterError

GROUP = "flexarm.link_models"

#: the link models flexarm ships: name → module
BUILTIN = {
    "lumped": "flexarm.plant.lumped",
    "beam": "flexarm.plant.beam_plant",
    "integrator": "flexarm.plant.integrator",
}

#: kind codes below this are flexarm's own
FIRST_EXTERNAL_KIND = 100

#: the models loaded and checked: name → module (built-in and registered)
_LOADED: dict[str, ModuleType] = {}
#: kind code → name, of every model in :data:`_LOADED`
_KINDS: dict[float, str] = {}


#: every name an entry-point scan found: a plant of another package's model validates its
#: name once per process, not once per PlantParams (a scan costs ≈ 10 ms)
_FOUND: set[str] = set()


def _registered() -> dict[str, str]:
    """The other packages' link models: name → module (the first registration of a name,
    and never a built-in name)."""
    found: dict[str, str] = {}
    for ep in entry_points(group=GROUP):
        if ep.name not in BUILTIN:
            found.setdefault(ep.name, ep.value)
    _FOUND.update(found)
    return found


def available() -> dict[str, str]:
    """Every link-model name → its module (built-in first, then the registered ones)."""
    return {**BUILTIN, **_registered()}


def is_registered(name: str) -> bool:
    """Whether ``name`` is a link model's (a built-in name needs no entry-point scan)."""
    return name in BUILTIN or name in _FOUND or name in _registered()


def choices() -> str:
    """The valid names, as an error message says them."""
    return (f"valid link models are {sorted(available())} (others register through the "
            f"entry-point group {GROUP!r})")


def unknown_name(name) -> str:
    """The message for a name that is no link model's."""
    return f"link_model = {name!r}: {choices()}"


def _check(name: str, where: str, mod: ModuleType) -> None:
    """A loaded model's declared ``NAME`` and ``KIND`` (see the module docstring)."""
    declared = getattr(mod, "NAME", None)
    if declared != name:
        raise ParameterError(f"link model {name!r} ({where}): its NAME = {declared!r} must be "
                             f"the name it is registered under, {name!r}")
    kind = getattr(mod, "KIND", None)
    external = name not in BUILTIN
    if (isinstance(kind, bool) or not isinstance(kind, (int, float)) or kind != int(kind)
            or (external and kind < FIRST_EXTERNAL_KIND) or kind < 0):
        low = FIRST_EXTERNAL_KIND if external else 0
        raise ParameterError(f"link model {name!r} ({where}): KIND = {kind!r} must be an "
                             f"integer ≥ {low} (its code in the plant vector's kind slot; "
                             f"codes below {FIRST_EXTERNAL_KIND} are flexarm's)")
    other = _KINDS.get(float(kind))
    if other is not None and other != name:
        raise ParameterError(
            f"link model {name!r} ({where}) declares KIND = {kind!r}, the code of link model "
            f"{other!r} ({_LOADED[other].__name__}): each link model needs its own code in the "
            f"plant vector's kind slot; choose another KIND ≥ {FIRST_EXTERNAL_KIND}")


def _load(name: str, where: str) -> ModuleType:
    mod = _LOADED.get(name)
    if mod is None:
        mod = import_module(where)
        if name not in BUILTIN:  # flexarm's own are checked by its tests
            _load_builtins()
            _check(name, where, mod)
        _LOADED[name] = mod
        _KINDS[float(mod.KIND)] = name
    return mod


def _load_builtins() -> None:
    for name, where in BUILTIN.items():
        _load(name, where)


def _load_registered() -> None:
    """Load and check every registered model (a clash is found however they are used)."""
    for name, where in _registered().items():
        _load(name, where)


def model_named(name: str) -> ModuleType:
    """The module of the link model called ``name``."""
    if name in BUILTIN:
        return _load(name, BUILTIN[name])
    if name not in _LOADED:
        if name not in _registered():
            raise ParameterError(unknown_name(name))
        _load_registered()
    return _LOADED[name]


def model_of_kind(kind: float) -> ModuleType | None:
    """The module of the link model whose ``KIND`` is ``kind`` (a plant vector's kind
    slot), or None. The built-in models are imported one by one until one matches (a
    lumped plant imports no other model), the registered ones only for another code."""
    kind = float(kind)
    name = _KINDS.get(kind)
    if name is not None:
        return _LOADED[name]
    for name, where in BUILTIN.items():
        if float(_load(name, where).KIND) == kind:
            return _LOADED[name]
    _load_registered()
    name = _KINDS.get(kind)
    return None if name is None else _LOADED[name]


def kinds() -> dict[float, str]:
    """Every kind code → its link model's name (every registered model loaded)."""
    _load_builtins()
    _load_registered()
    return {k: _KINDS[k] for k in sorted(_KINDS)}
