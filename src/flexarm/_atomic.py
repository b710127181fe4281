"""Files written whole or not at all: a temporary file beside the target, then a rename."""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path


def atomic_write(path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` for a temporary file beside ``path``, then rename it over ``path``.

    The rename (:func:`os.replace`) is atomic on POSIX, so a reader sees the old file or the
    new one, never a partial one. On any failure the temporary file is removed and ``path``
    is untouched. The temporary file is created by ``write`` like any new file (mode
    0o666 & ~umask), unlike :func:`tempfile.mkstemp`'s 0o600.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path
