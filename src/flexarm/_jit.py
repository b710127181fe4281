"""numba's ``njit`` with a compilation cache that cannot go stale.

numba keys its on-disk cache on the source file of each function only, so a
change in a function it calls from another module would silently reuse old
machine code. flexarm therefore caches under a directory named by a hash of
all of its own sources: any edit, upgrade or reinstall gets a fresh cache and
an unchanged package never compiles twice. ``NUMBA_CACHE_DIR`` set by the user
is respected as is; ``FLEXARM_CACHE_DIR`` moves flexarm's cache root
(default ``~/.cache/flexarm``).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from numba import njit, prange  # noqa: F401  (re-exported)


def _source_hash() -> str:
    root = Path(__file__).resolve().parent
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    base = os.environ.get("FLEXARM_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "flexarm")
    return Path(base) / "numba" / _source_hash()


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(cache_dir())
