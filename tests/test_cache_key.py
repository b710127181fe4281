"""The compiled-code cache follows what a kernel reads (:func:`flexarm._jit.file_key`).

As a contributor works: a copy of the package on a fresh cache, the CLI in a subprocess.
Editing a CLI help string compiles nothing (the compile notice does not appear, numba
records no compilation); editing a coefficient of the lumped model recompiles the run's
kernel and its number changes.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import flexarm
from flexarm._jit import import_closure

PACKAGE = Path(flexarm.__file__).resolve().parent
NOTICE = "compiling the simulation kernel (first run only)"
SETS = ["controller.kind=explicit-force", "sim.duration=4", "metrics.t_c=3",
        "metrics.t_p=3.5"]  # a small kernel, a short run in contact from ≈ 3 s
RUN = ["run", "paper-08", *(a for kv in SETS for a in ("--set", kv)), "--json", "-v"]
COUNT = ("import sys, json; from numba.core import event as ev\n"
         "rec = ev.RecordingListener(); ev.register('numba:compile', rec)\n"
         "from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario\n"
         f"s = apply_overrides(load_scenario('paper-08'), {SETS!r})\n"
         "r = run_scenario(s)\n"
         "print(json.dumps([sum(1 for _, e in rec.buffer if e.is_start), "
         "float(r['coupling_torque'][-1])]))\n")


@pytest.fixture
def tree(tmp_path):
    """A copy of flexarm's package on the path, its own fresh cache."""
    src = tmp_path / "src"
    shutil.copytree(PACKAGE, src / "flexarm", ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    # the first run's plant part compiled by a helper process whatever the load (the door
    # a user's first run opens: flexarm.sim.compile_ahead)
    env.update(PYTHONPATH=str(src), FLEXARM_CACHE_DIR=str(tmp_path / "cache"), COLUMNS="200",
               FLEXARM_COMPILE_AHEAD="1")
    return src / "flexarm", env


def _cli(env, *args):
    r = subprocess.run([sys.executable, "-m", "flexarm", *args], capture_output=True,
                       text=True, env=env, timeout=900)
    assert r.returncode in (0, 1), r.stderr
    return r


def _compiles_and_force(env):
    r = subprocess.run([sys.executable, "-c", COUNT], capture_output=True, text=True, env=env,
                       timeout=900, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert text.count(old) == 1, old
    path.write_text(text.replace(old, new))


def test_no_kernel_imports_the_command_line():
    """The kernels' files import nothing of the CLI, the report or the studies."""
    for f in ("sim/_loop.py", "sim/_lockstep.py", "control/apidsmc.py", "plant/beam_plant.py"):
        names = {p.relative_to(PACKAGE).parts[0] for p in import_closure(PACKAGE / f)}
        assert not names & {"cli", "report", "studies", "tuning", "evaluation", "io"}, (f, names)


def test_edit_help_string_compiles_nothing_edit_model_recompiles(tree):
    pkg, env = tree
    first = _cli(env, *RUN)
    assert NOTICE in first.stderr  # a fresh cache: compiled
    assert list(Path(env["FLEXARM_CACHE_DIR"]).rglob("*.ahead.lock"))  # with the helper
    _, torque = _compiles_and_force(env)

    _edit(pkg / "cli" / "run.py", 'help="Print one JSON object instead of a table."',
          'help="Print one JSON object (edited) instead of a table."')
    again = _cli(env, *RUN)
    assert NOTICE not in again.stderr, again.stderr
    assert json.loads(again.stdout) == json.loads(first.stdout)
    n, torque_again = _compiles_and_force(env)
    assert n == 0 and torque_again == torque  # nothing compiled, the same number

    _edit(pkg / "plant" / "lumped.py", "    k2 = 2.0 * c / l\n", "    k2 = 2.2 * c / l\n")
    edited = _cli(env, *RUN)
    assert NOTICE in edited.stderr  # the model changed: its kernel compiles again
    n, torque_edited = _compiles_and_force(env)
    assert n == 0  # and is cached again
    assert torque_edited != torque
