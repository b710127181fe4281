"""The parts of numba that are not its public API and that flexarm uses: all of them here.

numba documents ``njit`` and its options, ``overload``, ``numba.core.event`` and the
dispatcher's ``stats``; flexarm needs four things beyond that:

* a **cache locator** (``numba.core.caching._CacheLocator`` and
  ``_SourceFileBackedLocatorMixin``, registered in ``CacheImpl._locator_classes``), to put
  flexarm's compiled code under a directory keyed by what it reads (:mod:`flexarm._jit`);
* the **index file** of a dispatcher's cache (``dispatcher._cache._cache_file._index_path``),
  to tell whether a kernel is cached without compiling it
  (:mod:`flexarm.sim.compile_cache`);
* ``numba.np.unsafe.ndarray.to_fixed_tuple``, an array as a tuple of scalars (the state in
  registers, :mod:`flexarm.plant._advance`);
* the ``_nrt`` option of ``njit``, to compile the lockstep sample loop without reference
  counting (:mod:`flexarm.sim._lockstep`).

:func:`check` tests each against the installed numba and raises one error naming what
moved; ``tests/test_numba_internals.py`` calls it, so a numba release that changes one
fails the suite loudly, by name, before anything else does. ``pyproject.toml`` pins numba
to the releases this was tested with (see ``docs/compiling.md`` for moving the bound).
"""

from __future__ import annotations

import numba
from numba.core import caching

#: name -> what flexarm uses it for (the test's and the error's words)
INTERNALS = {
    "numba.core.caching._CacheLocator": "the base of flexarm's cache locator",
    "numba.core.caching._SourceFileBackedLocatorMixin": "its source-file stamp",
    "numba.core.caching.CacheImpl._locator_classes": "registering the locator",
    "Dispatcher._cache._cache_file._index_path": "whether a kernel is cached",
    "numba.np.unsafe.ndarray.to_fixed_tuple": "an array state as a tuple",
    "njit(_nrt=...)": "the lockstep loop without reference counting",
}


class NumbaInternalsChanged(ImportError):
    """A numba internal flexarm uses is gone or changed (see :data:`INTERNALS`)."""


def _fail(name: str, why: str):
    raise NumbaInternalsChanged(
        f"numba {numba.__version__}: {name} ({INTERNALS[name]}) {why}; flexarm supports the "
        "numba releases pinned in its pyproject.toml")


def locator_bases() -> tuple[type, type]:
    """The base classes of a source-file-backed numba cache locator."""
    return caching._SourceFileBackedLocatorMixin, caching._CacheLocator


def register_locator(cls: type) -> None:
    """Make ``cls`` the first locator numba asks for a function's cache directory."""
    if cls not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, cls)


def index_path(dispatcher) -> str:
    """The path of the index file of ``dispatcher``'s on-disk cache (exists once cached)."""
    return dispatcher._cache._cache_file._index_path


def to_fixed_tuple():
    """numba's ``to_fixed_tuple(array, n)`` intrinsic."""
    from numba.np.unsafe.ndarray import to_fixed_tuple as f

    return f


def nrt_option(enabled: bool) -> dict:
    """The ``njit`` keyword that turns reference counting on or off."""
    return {"_nrt": bool(enabled)}


def check() -> None:
    """Raise :class:`NumbaInternalsChanged` naming the first internal that is not as used."""
    for attr in ("_CacheLocator", "_SourceFileBackedLocatorMixin", "CacheImpl"):
        if not hasattr(caching, attr):
            _fail(f"numba.core.caching.{attr}" if attr != "CacheImpl"
                  else "numba.core.caching.CacheImpl._locator_classes", "is gone")
    if not isinstance(getattr(caching.CacheImpl, "_locator_classes", None), list):
        _fail("numba.core.caching.CacheImpl._locator_classes", "is not a list")
    for method in ("get_cache_path", "from_function", "get_source_stamp",
                   "get_suitable_cache_subpath"):
        if not any(hasattr(b, method) for b in locator_bases()):
            _fail("numba.core.caching._CacheLocator", f"has no {method}")
    try:
        to_fixed_tuple()
    except ImportError:
        _fail("numba.np.unsafe.ndarray.to_fixed_tuple", "cannot be imported")
    from numba.core.options import TargetOptions  # noqa: F401  (public enough: njit's own)
    from numba.core.cpu import CPUTargetOptions

    if "_nrt" not in dir(CPUTargetOptions):
        _fail("njit(_nrt=...)", "is not an option of the CPU target")

    @numba.njit(cache=True)
    def probe(x):  # in flexarm's file: cached under flexarm's directory
        return x + 1.0

    probe(1.0)
    try:
        path = index_path(probe)
    except AttributeError as exc:
        _fail("Dispatcher._cache._cache_file._index_path", f"is gone ({exc})")
    if not isinstance(path, str) or not path.endswith(".nbi"):
        _fail("Dispatcher._cache._cache_file._index_path", f"is {path!r}, not an .nbi file")
