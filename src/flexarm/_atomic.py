"""Files written whole or not at all: a temporary file beside the target, then a rename."""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def clean_stale(path) -> list[Path]:
    """Remove the temporary files a killed writer left beside ``path`` (their process is gone).

    Temporary names carry the writer's pid (``.NAME.PID.XXXXXXXX.tmp``); a file of a live
    process, this one included, is left alone. Returns the files removed.
    """
    path = Path(path)
    removed = []
    prefix = f".{path.name}."
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return removed
    for old in entries:
        name = old.name
        if not (name.startswith(prefix) and name.endswith(".tmp")):
            continue
        pid_text = name[len(prefix):].split(".", 1)[0]
        if not pid_text.isdigit() or int(pid_text) == os.getpid() or _alive(int(pid_text)):
            continue
        try:
            old.unlink()
            removed.append(old)
        except OSError:
            pass
    return removed


def write_bytes(path, data) -> Path:
    """Write ``data`` (bytes or a memoryview, e.g. a NetCDF file built in memory) atomically.

    Building a file in memory first keeps the library that builds it (h5py) off the disk:
    a full disk is then a plain :class:`OSError` of this write, not a crash inside it.
    """
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    return atomic_write(path, write)


def atomic_write(path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` for a temporary file beside ``path``, then rename it over ``path``.

    The rename (:func:`os.replace`) is atomic on POSIX, so a reader sees the old file or the
    new one, never a partial one. On any failure the temporary file is removed and ``path``
    is untouched. The temporary file is created by ``write`` like any new file (mode
    0o666 & ~umask), unlike :func:`tempfile.mkstemp`'s 0o600.
    """
    path = Path(path)
    clean_stale(path)  # what a killed earlier write left here
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and exc.filename is None and exc.errno is not None:
            # a write that failed half-way (disk full, I/O error) says which file it was
            raise OSError(exc.errno, f"{exc.strerror or exc} (writing {path})") from exc
        raise
    return path
