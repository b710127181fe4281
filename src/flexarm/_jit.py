"""numba's ``njit`` with a compilation cache that cannot go stale.

numba keys its on-disk cache on the source file of each function only, so a change in
a function it calls from another module would silently reuse old machine code. flexarm
therefore caches its own functions (and the loops it generates, :mod:`flexarm.sim._codegen`)
under a directory named by a hash of all of its sources: any edit, upgrade or reinstall
gets a fresh cache and an unchanged package never compiles twice.

The base directory is ``NUMBA_CACHE_DIR`` when set, else ``FLEXARM_CACHE_DIR``, else
``~/.cache/flexarm`` (``$XDG_CACHE_HOME/flexarm``); the source hash is always a level
below it. Only flexarm's files are redirected (a cache locator that claims them): other
libraries' numba caches stay where numba puts them.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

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


def _is_flexarm_file(py_file: str) -> bool:
    try:
        path = Path(py_file).resolve()
    except OSError:  # pragma: no cover - unreadable path
        return False
    return path.is_relative_to(PACKAGE_ROOT) or path.is_relative_to(generated_dir())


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
