"""Shared by the report tests: one ``flexarm report --quick`` run per session."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).with_name("flexarm")
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "flexarm"]


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory):
    """``flexarm report --quick -o DIR`` through the console script (not a TTY: no progress)."""
    out = tmp_path_factory.mktemp("report")
    proc = subprocess.run([*COMMAND, "report", "--quick", "-o", str(out)], capture_output=True,
                          text=True, timeout=1200, env={**os.environ, "COLUMNS": "200"})
    return out, proc
