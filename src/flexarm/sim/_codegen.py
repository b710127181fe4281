"""Instances of the loop templates for a link model and a compiled controller.

:mod:`flexarm.sim._sample` (one sample of the closed loop over an advance),
:mod:`flexarm.sim._loop` (the closed loop and its batches over a plant's advance and a
controller's step) and :mod:`flexarm.sim._lockstep` (the same batch in blocks of lanes) are
each written once, as ordinary modules bound to the lumped model's advance
(:mod:`flexarm.plant._advance`) and the hold controller. For another pair this module
names the hooks — the model's advance (:func:`flexarm.plant.model.advance_module`) and the
controller's step — and :func:`flexarm.kernel.codegen.instantiate` writes and imports the
copy: numba compiles each instance with the hooks inlined and caches it on disk.
"""

from __future__ import annotations

import sys
from types import ModuleType

from .._jit import claim_module_caches
from ..kernel.codegen import INSTANCES, instantiate, source_of
from ..plant import _advance as _advance_template
from ..plant.model import advance_module
from . import _lockstep as _lockstep_template
from . import _loop as _loop_template
from . import _sample as _sample_template

def sample_module(model: ModuleType, nx: int) -> ModuleType:
    """The :mod:`flexarm.sim._sample` instance (one sample of the closed loop) for link-model
    module ``model`` with an ``nx``-slot state."""
    key = ("sample", model.__name__, nx)
    if key in INSTANCES:
        return INSTANCES[key]
    adv = advance_module(model, nx)
    if adv is _advance_template:
        mod = _sample_template
    else:
        mod = instantiate(_sample_template, f"import {adv.__name__} as plant\n",
                          [source_of(model)],
                          f"sample_{model.__name__.rsplit('.', 1)[-1]}_{nx}")
    INSTANCES[key] = mod
    return mod


def sampled_module(template: ModuleType, model: ModuleType, nx: int) -> ModuleType:
    """The instance of ``template`` — a module whose block of hook imports is the one line
    ``from flexarm.sim import _sample as sample`` (e.g. :mod:`flexarm.envs._step`) — bound
    to the :func:`sample_module` of link model ``model`` (``nx`` slots): the template itself
    for the lumped model."""
    key = ("sampled", template.__name__, model.__name__, nx)
    if key in INSTANCES:
        return INSTANCES[key]
    smp = sample_module(model, nx)
    if smp is _sample_template:
        mod = template
    else:
        stem = template.__name__.rsplit(".", 1)[-1].lstrip("_")
        mod = instantiate(template, f"import {smp.__name__} as sample\n",
                          [source_of(model), source_of(template)],
                          f"{stem}_{model.__name__.rsplit('.', 1)[-1]}_{nx}")
    INSTANCES[key] = mod
    return mod


def step_reference(step) -> tuple[str, str]:
    """(module, name) under which the compiled step function ``step`` can be imported."""
    py_func = getattr(step, "py_func", None)
    if py_func is None or not hasattr(step, "compile"):
        raise TypeError(f"a compiled controller's step must be a numba @njit function, got "
                        f"{step!r}")
    module, name = py_func.__module__, py_func.__name__
    if getattr(sys.modules.get(module), name, None) is not step:
        raise TypeError(f"the step function {module}.{name} must be defined at the top level "
                        "of an importable module (so the generated loop can import it)")
    return module, name


def _controlled_module(template: ModuleType, stem: str, model: ModuleType, nx: int,
                       step, sizes: tuple[int, ...] | None = None,
                       with_sample: bool = False) -> ModuleType:
    """The instance of a template bound to a plant advance and a controller step (the
    closed loop, the lockstep batch; ``sizes``: the lockstep's vector lengths, its
    ``SIZES``; ``with_sample``: the template also imports the model's one-sample module as
    ``sample``): the template itself for its own pair."""
    module, name = step_reference(step)
    sizes = None if sizes is None else tuple(int(v) for v in sizes)
    key = (stem, model.__name__, nx, module, name, sizes)
    if key in INSTANCES:
        return INSTANCES[key]
    claim_module_caches(sys.modules[module])  # a user's step: its cache goes stale with ours
    adv = advance_module(model, nx)
    if adv is _advance_template and step is template.controller_step and (
            sizes is None or sizes == template.SIZES):
        mod = template
    else:
        hooks = f"import {adv.__name__} as plant\n"
        if with_sample:
            hooks += f"import {sample_module(model, nx).__name__} as sample\n"
        hooks += f"from {module} import {name} as controller_step\n"
        if sizes is not None:
            hooks += f"\nSIZES = {sizes!r}\n"
        mod = instantiate(template, hooks,
                          [source_of(model), source_of(sys.modules[module])],
                          f"{stem}_{model.__name__.rsplit('.', 1)[-1]}_{name}")
    INSTANCES[key] = mod
    return mod


def loop_module(model: ModuleType, nx: int, step) -> ModuleType:
    """The :mod:`flexarm.sim._loop` instance for link model ``model`` (``nx`` slots) and the
    compiled controller step ``step(k, t, y, cp, cs, out) -> u``."""
    return _controlled_module(_loop_template, "loop", model, nx, step, with_sample=True)


def lockstep_module(model: ModuleType, nx: int, step, sizes: tuple[int, int, int, int]
                    ) -> ModuleType:
    """The :mod:`flexarm.sim._lockstep` instance (the lockstep batch kernel) for link model
    ``model`` (``nx`` slots) and the compiled controller step ``step``: the same hooks as
    :func:`loop_module`'s instance, and ``sizes`` = (plant vector, controller parameter
    vector, controller state, internals row) lengths, the compile-time row offsets of its
    block layout (an instance per sizes)."""
    return _controlled_module(_lockstep_template, "lockstep", model, nx, step, sizes)
