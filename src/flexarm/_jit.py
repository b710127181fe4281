"""numba's ``njit`` with a compilation cache that cannot go stale.

numba keys its on-disk cache on the source file of each function only, so a change in
a function it calls from another module would silently reuse old machine code. flexarm
therefore caches its own functions (and the loops it generates, :mod:`flexarm.sim._codegen`)
under a directory named by a hash of all of its sources: any edit, upgrade or reinstall
gets a fresh cache and an unchanged package never compiles twice.

The base directory is ``NUMBA_CACHE_DIR`` when set, else ``FLEXARM_CACHE_DIR``, else
``~/.cache/flexarm`` (``$XDG_CACHE_HOME/flexarm``); the source hash is always a level
below it. Only flexarm's files are redirected (a cache locator that claims them): other
libraries' numba caches stay where numba puts them — except a user's compiled controller
(:func:`claim_module_caches`): flexarm compiles it into its own kernels, for flexarm's own
numba types, so its cache must go stale with flexarm's sources too.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path
from types import ModuleType

import numba
from numba import njit, prange  # noqa: F401  (re-exported)
from numba.core import caching

PACKAGE_ROOT = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def source_hash() -> str:
    """Hash of numba's version and every source file of the package."""
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(PACKAGE_ROOT.rglob("*.py")):
        h.update(path.relative_to(PACKAGE_ROOT).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_base() -> Path:
    """The base directory in force (see the module docstring)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("FLEXARM_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                                ".cache")
        base = os.path.join(xdg, "flexarm")
    return Path(base)


def cache_dir() -> Path:
    """Where flexarm's compiled code is cached: ``<base>/flexarm-numba/<source hash>``."""
    return cache_base() / "flexarm-numba" / source_hash()


def generated_dir() -> Path:
    """Where the generated loop modules (:mod:`flexarm.sim._codegen`) are written."""
    return cache_dir() / "generated"


#: files outside the package whose numba caches flexarm owns (:func:`claim_module_caches`)
_CLAIMED: set[Path] = set()


def _resolved(py_file: str) -> Path | None:
    try:
        return Path(py_file).resolve()
    except OSError:  # pragma: no cover - unreadable path
        return None


def _is_flexarm_file(py_file: str) -> bool:
    path = _resolved(py_file)
    if path is None:  # pragma: no cover
        return False
    return (path.is_relative_to(PACKAGE_ROOT) or path.is_relative_to(generated_dir())
            or path in _CLAIMED)


def claim_module_caches(module: ModuleType) -> list[str]:
    """Move the on-disk caches of the numba functions in ``module``'s namespace that live
    outside flexarm (a user's controller step and what it imports) under :func:`cache_dir`.

    flexarm's kernels call such a step with flexarm's own numba types (the lockstep
    kernel's lane views, :mod:`flexarm.sim._lanerow`); numba would key the step's cache on
    the user's file alone, so after a flexarm upgrade it would load an index that pickles
    types which have changed or gone — an ``AttributeError`` deep in numba, or machine
    code for an old memory layout. Under the source-hash directory a changed flexarm gets
    a fresh cache. Functions compiled without ``cache=True`` are left alone. Returns the
    qualified names of the functions whose caches were moved."""
    moved = []
    for obj in list(vars(module).values()):
        py_func = getattr(obj, "py_func", None)
        cache = getattr(obj, "_cache", None)
        if (py_func is None or not hasattr(obj, "enable_caching")
                or type(cache).__name__ != "FunctionCache"):
            continue  # not a numba dispatcher, or one that does not cache
        py_file = py_func.__code__.co_filename
        path = _resolved(py_file)
        if path is None or path.is_relative_to(PACKAGE_ROOT):
            continue
        if not Path(cache.cache_path).is_relative_to(cache_dir()):
            _CLAIMED.add(path)
            obj.enable_caching()  # a new FunctionCache: its locator is now ours
        moved.append(f"{py_func.__module__}.{py_func.__qualname__}")
    return moved


class FlexarmCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba cache locator for flexarm's files: under :func:`cache_dir`, nothing else."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_dir() / self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self):
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _is_flexarm_file(py_file):
            return None
        return super().from_function(py_func, py_file)


if FlexarmCacheLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, FlexarmCacheLocator)


def call_compiled(dispatcher, *args):
    """``dispatcher(*args)``, its first compilation in this process done under a lock file
    shared by every process that uses the same cache (:func:`cache_dir`).

    A kernel takes 30 to 120 s to compile; worker processes that start together on a cold
    cache (a Dask cluster, the tuner's workers, parallel CLI runs, pytest-xdist) would each
    compile the same kernel. Under the lock the first compiles and writes the cache, the
    others then load it. Only the compilation is serialised, not the run: the kernel is
    compiled for the arguments' types (``numba.typeof``, the types the call itself resolves)
    and then called outside the lock. A cache directory that cannot take a lock file only
    loses the sharing."""
    if not dispatcher.signatures:
        from filelock import FileLock

        sig = tuple(numba.typeof(a) for a in args)
        name = f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__qualname__}"
        try:
            (cache_dir() / "locks").mkdir(parents=True, exist_ok=True)
            lock = FileLock(str(cache_dir() / "locks" / f"{name}.lock"))
            with lock:
                dispatcher.compile(sig)
        except OSError:  # pragma: no cover - a read-only cache: compile unshared
            dispatcher.compile(sig)
    return dispatcher(*args)
