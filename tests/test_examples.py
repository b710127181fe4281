"""Every example script runs and saves its PNG (short duration via FLEXARM_EXAMPLE_DURATION)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py") if not p.name.startswith("_"))
PNG = b"\x89PNG\r\n\x1a\n"


def test_there_is_a_script_per_figure():
    assert {"fig7.py", "fig8.py", "fig9.py", "fig14_15.py", "table3.py"} <= set(SCRIPTS)


def test_every_example_saves_a_png(tmp_path):
    # one interpreter for all the scripts (each would pay ~1 s of start-up and numba loading)
    driver = "\n".join([
        "import os, runpy, sys",
        f"sys.path.insert(0, {str(EXAMPLES)!r})",
        *(f"sys.argv = [{s!r}, {str(tmp_path / (s[:-3] + '.png'))!r}]; "
          f"runpy.run_path({str(EXAMPLES / s)!r}, run_name='__main__')" for s in SCRIPTS),
    ])
    proc = subprocess.run([sys.executable, "-c", driver], capture_output=True, text=True,
                          timeout=600, env={**os.environ, "FLEXARM_EXAMPLE_DURATION": "4.0"})
    assert proc.returncode == 0, proc.stderr
    expected = [s[:-3] + ".png" for s in SCRIPTS] + ["fig15.png"]
    for name in expected:
        path = tmp_path / name
        assert path.is_file(), (name, proc.stdout, proc.stderr)
        assert path.read_bytes()[:8] == PNG and path.stat().st_size > 10_000, name


@pytest.mark.parametrize("script", ["fig7.py"])
def test_an_example_runs_as_a_plain_script(tmp_path, script):
    out = tmp_path / "x.png"
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), str(out), "--duration", "2"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == PNG
