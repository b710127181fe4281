"""The link-model interface: the models by name and kind, and the array-side functions of each.

A link model is a module that supplies the compiled hooks of
:mod:`flexarm.plant.lumped`'s table (``consts``, ``link``, ``deriv``, ``events``, ``reset``,
``input_jump``, ``measure``, ``initial_mode``), its declared ``EVENTS``/``EVENT_TOL``/``NEV``
(the common event codes of :mod:`flexarm.plant.layout`), ``NAME``, ``KIND`` (the code in
the plant vector's kind slot) and the Python-side ``plant_array``, ``with_derived``,
``initial_state``, ``state_size`` and ``state_names``. ``link`` and ``measure`` read the
state, the mode and the parameters in ``C``, never the held input (a sample's measurement
is taken as the input jumps: the compiled loops pass the last interval's constants, the
Python loop those of u = 0). The integrator and the closed loop are written once over the
hooks (:mod:`flexarm.plant._advance`, :mod:`flexarm.sim._loop`) and instantiated per model by
:mod:`flexarm.sim._codegen`.

Adding a model: write its module (in any package: decorate its hooks with :func:`hook`)
and register it under the entry-point group ``flexarm.link_models``; the names, the kind
codes and their checks are :mod:`flexarm.plant.registry`'s. Nothing here names a model.
"""

from __future__ import annotations

import threading
from types import ModuleType

import numpy as np

from .._jit import INLINE_IN_LANES, claim_module_caches, njit
from ..errors import ParameterError
from ..kernel.codegen import INSTANCES, instantiate, source_of
from . import _advance as _advance_template
from . import registry
from .layout import P_KIND


def hook(fn):
    """Compile a link model's hook: numba ``@njit``, cached on disk, its body inlined into
    the lockstep batch kernel's lane loops (which LLVM vectorises) and called everywhere
    else (what flexarm's own models do)."""
    return njit(cache=True, inline=INLINE_IN_LANES)(fn)


def model_named(name: str) -> ModuleType:
    """The module of the link model called ``name`` (:func:`flexarm.plant.registry.model_named`)."""
    return registry.model_named(name)


def model_of(p: np.ndarray) -> ModuleType:
    """The link-model module of plant vector ``p`` (by its kind slot)."""
    kind = float(p[P_KIND]) if len(p) else None
    mod = None if kind is None else registry.model_of_kind(kind)
    if mod is None:
        raise ParameterError(f"plant_vector kind slot p[{P_KIND}] = {kind!r}: valid kinds are "
                             f"{registry.kinds()}")
    return mod


def state_size(p: np.ndarray) -> int:
    return int(model_of(p).state_size(p))


def advance_module(model: ModuleType, nx: int) -> ModuleType:
    """The :mod:`flexarm.plant._advance` instance for link-model module ``model`` with an
    ``nx``-slot state."""
    key = ("advance", model.__name__, nx)
    if key in INSTANCES:
        return INSTANCES[key]
    if model is _advance_template.model and nx == _advance_template.NX:
        mod = _advance_template
    else:
        claim_module_caches(model)  # a model of another package: its cache goes stale with ours
        hooks = f"import {model.__name__} as model\n\nNX = {int(nx)}\n"
        mod = instantiate(_advance_template, hooks, [source_of(model)],
                          f"advance_{model.__name__.rsplit('.', 1)[-1]}_{nx}")
    INSTANCES[key] = mod
    return mod


def compiled(p: np.ndarray) -> ModuleType:
    """The compiled integrator instance (:mod:`flexarm.plant._advance`) of p's link model."""
    return advance_module(model_of(p), state_size(p))


def advance_of(name: str, nx: int | None = None) -> ModuleType:
    """The compiled integrator instance of the link model called ``name`` with an
    ``nx``-slot state (default: the model's ``NX``): what a controller's lane form names as
    the advance of its inner model (:class:`flexarm.control.base.LaneForm`), by a public
    name. For the lumped model it is the instance APIDSMC's fictitious arm runs."""
    mod = model_named(name)
    if nx is None:
        nx = getattr(mod, "NX", None)
        if nx is None:
            raise ParameterError(f"advance_of({name!r}): the model's state size depends on "
                                 "its plant vector; give nx (its state_size(p))")
    return advance_module(mod, int(nx))


def plant_vector(plant) -> np.ndarray:
    """Kernel parameter vector of validated :class:`~flexarm.params.PlantParams`."""
    return model_named(plant.link_model).plant_array(plant)


def with_derived(p: np.ndarray) -> np.ndarray:
    """A copy of plant vector p with its derived slots recomputed from the primary ones.

    Use after editing a primary slot by hand (e.g. ``p[P_LAM]``): the kernel reads the
    derived slots (M⁻¹ of eq. 13) and never recomputes them itself.
    """
    q = np.array(p, dtype=float, copy=True)
    if q.ndim != 1 or not np.all(np.isfinite(q)):
        raise ParameterError(f"plant_vector must be a finite 1-D vector; got {p!r}")
    return model_of(q).with_derived(q)


def initial_state(p: np.ndarray, initial) -> np.ndarray:
    """State vector of an :class:`~flexarm.params.InitialState` for plant vector p (rigid-body
    angles and rates of the motor and tip; the link starts undeflected beyond that)."""
    return model_of(p).initial_state(p, initial)


#: the last plant vectors' fastest rates, by their bytes: a study checks a variant's
#: sub-steps and then batches it, two calls for one plant vector (≈ 0.3 ms each)
_RATES: dict[bytes, float] = {}
_RATES_KEPT = 256
#: the table's lock: threads (identification's pool of runs) evict the same oldest entry
_RATES_LOCK = threading.Lock()


def fastest_rate(p: np.ndarray) -> float:
    """|fastest eigenvalue| of the plant linearised at rest, free and in contact [1/s]."""
    key = np.ascontiguousarray(p, dtype=np.float64).tobytes()
    rate = _RATES.get(key)
    if rate is None:
        rate = _fastest_rate(p)
        with _RATES_LOCK:
            if len(_RATES) >= _RATES_KEPT:
                _RATES.pop(next(iter(_RATES)))  # the oldest
            _RATES[key] = rate
    return rate


def _fastest_rate(p: np.ndarray) -> float:
    return float(fastest_rates(np.asarray(p, dtype=float)[None, :])[0])


#: the finite-difference step of the Jacobian at rest
_JAC_STEP = 1e-7


def fastest_rates(P: np.ndarray) -> np.ndarray:
    """:func:`fastest_rate` of every row of a stack of plant vectors ``P`` (n, NP): the
    Jacobians at rest of each row (free and in contact) by forward differences of the
    compiled right-hand side (:func:`flexarm.plant._advance.rest_jacobians`), their
    eigenvalues in one batched LAPACK call (a study's variants, thousands at a time)."""
    P = np.asarray(P, dtype=float)
    if P.ndim != 2:
        raise ParameterError(f"fastest_rates: P must be a stack of plant vectors (n, NP); "
                             f"got shape {P.shape}")
    rates = np.zeros(P.shape[0])
    groups: dict[tuple, list[int]] = {}
    for kind in np.unique(P[:, P_KIND]):  # rows of one model and state size share a call
        of_kind = np.flatnonzero(P[:, P_KIND] == kind)
        mod = model_of(P[of_kind[0]])
        for i in of_kind:
            groups.setdefault((float(kind), int(mod.state_size(P[i]))), []).append(int(i))
    for (_, n), rows in groups.items():
        a = np.zeros((len(rows), 2, n, n))
        compiled(P[rows[0]]).rest_jacobians(np.ascontiguousarray(P[rows]), _JAC_STEP, a)
        rates[rows] = np.max(np.abs(np.linalg.eigvals(a)), axis=(1, 2))
    return rates


# ---- the compiled array-form functions of p's model (for Python callers and tests)
def rhs(x, mode, u, p, dx) -> None:
    """ẋ = f(x, mode, u) into dx."""
    compiled(p).rhs(x, mode, u, p, dx)


def event_values(x, mode, u, p, g) -> None:
    compiled(p).event_values(x, mode, u, p, g)


def apply_event(ev, x, mode, u, p) -> None:
    compiled(p).apply_event(ev, x, mode, u, p)


def initial_mode(x, p, mode) -> None:
    compiled(p).initial_mode(x, p, mode)


def outputs(x, mode, p, y) -> None:
    """True plant signals (θm, θ̇m, θt, θ̇t, θc, θ̇c, F_e, Γ_l, contact, slip) into y."""
    compiled(p).outputs(x, mode, p, y)


def update_mode_for_input(x, mode, u, p) -> bool:
    """At a sample instant the held input jumps: a stuck motor may break away."""
    return bool(compiled(p).update_mode_for_input(x, mode, u, p))
