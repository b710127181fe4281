"""One process per study directory: a lock file (``filelock``) that says who holds it.

A second ``flexarm sweep``/``mc``/``study`` on a directory in use stops at once with a
:class:`~flexarm.errors.ParameterError` naming the holder (pid, host, start time) instead of
computing everything a second time. The lock is released when the study ends, however it
ends; a killed holder's lock is free again (the operating system drops it).
"""

from __future__ import annotations

import json
import os
import socket
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

from ..errors import ParameterError

__all__ = ["LOCK", "OWNER", "study_lock"]

LOCK = ".study.lock"
OWNER = ".study.lock.owner"


@contextmanager
def study_lock(directory):
    """Hold the lock of ``directory`` (created if needed) for the body of the ``with``."""
    from filelock import FileLock, Timeout

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    lock = FileLock(str(directory / LOCK), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        try:
            who = json.loads((directory / OWNER).read_text(encoding="utf-8"))
            holder = (f"pid {who.get('pid')} on {who.get('host')}, started "
                      f"{who.get('started')}")
        except (OSError, ValueError):
            holder = "another process"
        raise ParameterError(f"output directory {str(directory)!r} is in use by another "
                             f"flexarm study ({holder}); wait for it to finish or choose "
                             "another output directory (-o)") from None
    owner = directory / OWNER
    try:
        owner.write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                     "started": datetime.now(UTC).isoformat(timespec="seconds")}),
                         encoding="utf-8")
        yield
    finally:
        try:
            owner.unlink()
        except OSError:
            pass
        lock.release()
