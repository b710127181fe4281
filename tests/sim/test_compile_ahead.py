"""A cold single run compiles the plant's part of its kernel in a helper process
(flexarm.sim.compile_ahead): the helper compiles it for the very types the run calls it
with, into the shared cache, and the run loads it from there."""

from __future__ import annotations

import os
import subprocess
import sys

import numba
import pytest

from flexarm.io.scenario import load_scenario
from flexarm.plant import lumped
from flexarm.sim import compile_ahead


def test_no_helper_when_switched_off_or_on_one_core(monkeypatch):
    monkeypatch.setattr(compile_ahead, "compiled_or_cached", lambda d: False)  # a cold cache
    monkeypatch.setenv(compile_ahead.ENV_SWITCH, "0")
    assert compile_ahead.start(lumped, 6).process is None
    monkeypatch.delenv(compile_ahead.ENV_SWITCH)
    monkeypatch.setattr(compile_ahead, "_cores", lambda: 1)
    helper = compile_ahead.start(lumped, 6)
    assert helper.process is None
    helper.finish()  # nothing to wait for
    helper.stop()
    monkeypatch.setattr(compile_ahead, "_cores", lambda: 2)
    monkeypatch.setattr(compile_ahead, "_idle_core", lambda: False)  # both cores busy
    assert compile_ahead.start(lumped, 6).process is None


def test_idle_core_counts_the_runnable_processes(monkeypatch):
    monkeypatch.setattr(compile_ahead, "_cores", lambda: 2)
    monkeypatch.setattr(compile_ahead, "_runnable", lambda: 1)
    assert compile_ahead._idle_core()  # only this process runs
    monkeypatch.setattr(compile_ahead, "_runnable", lambda: 3)
    assert not compile_ahead._idle_core()  # two others run
    monkeypatch.setattr(compile_ahead, "_runnable", lambda: None)  # not Linux
    monkeypatch.setattr(os, "getloadavg", lambda: (1.7, 1.0, 1.0))
    assert not compile_ahead._idle_core()
    monkeypatch.setattr(os, "getloadavg", lambda: (0.4, 1.0, 1.0))
    assert compile_ahead._idle_core()
    if os.path.exists("/proc/loadavg"):
        monkeypatch.undo()
        assert compile_ahead._runnable() >= 1  # this process runs


def test_a_helper_is_stopped_and_reaped():
    """A run that raises before its kernel leaves no process behind."""
    helper = compile_ahead.Helper(subprocess.Popen([sys.executable, "-c",
                                                    "import time; time.sleep(60)"]))
    process = helper.process
    del helper
    assert process.returncode is not None


_RUN_AFTER_THE_HELPER = """
from flexarm import simulate
from flexarm.analysis.metrics import paper_metrics
from flexarm.io.scenario import load_scenario
from flexarm.io.scenario import load_scenario
from flexarm.plant import lumped
from flexarm.sim import compile_ahead
s = load_scenario("paper-08")
result = simulate(s.plant, s.controller, s.sim)
paper_metrics(result)
for d, sig in compile_ahead.plant_jobs(lumped, 6):
    st = d.stats
    print(d.py_func.__qualname__, sum(st.cache_hits.values()), sum(st.cache_misses.values()))
"""


def test_the_helper_compiles_what_a_run_then_loads(tmp_path):
    """As a user's first run meets it, on a fresh cache: the helper as a process of its own
    (``python -m flexarm.sim.compile_ahead``), then a run with its metrics in another
    process, without a helper: every function the helper compiled is loaded from the
    cache there, none compiled again. A type of the helper's that differs from the run's
    fails here, by name."""
    env = {**os.environ, "FLEXARM_CACHE_DIR": str(tmp_path), compile_ahead.ENV_SWITCH: "0"}
    env.pop("NUMBA_CACHE_DIR", None)
    done = subprocess.run([sys.executable, "-m", "flexarm.sim.compile_ahead",
                           "flexarm.plant.lumped", "6"], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "compiled 5 functions of flexarm.plant.lumped" in done.stderr
    out = subprocess.run([sys.executable, "-c", _RUN_AFTER_THE_HELPER], env=env,
                         capture_output=True, text=True, timeout=600, check=True).stdout
    rows = [line.split() for line in out.splitlines()]
    assert {r[0] for r in rows} == {"sample_measure", "sample_hold", "rest_jacobians",
                                    "initial_mode", "metrics_from_trace__python"}
    for name, hits, misses in rows:
        assert (hits, misses) == ("1", "0"), f"{name}: compiled again by the run"


@pytest.mark.skipif(numba.config.DISABLE_JIT, reason="compiled code only")
def test_a_failing_step_is_left_to_the_loops_compile():
    class Loop:
        controller_step = numba.njit(lambda k, t, ym, cp, cs, row: undefined_name)  # noqa: F821

    compile_ahead.compile_step(Loop)  # no error here
    compile_ahead.compile_step(object())  # no step at all


def test_an_input_refused_before_the_step_compiles(monkeypatch):
    """A first run whose inputs are refused (here: its sub-steps) is refused before the
    controller's step is compiled; its helper does not outlive it."""
    from flexarm.errors import ParameterError
    from flexarm.sim import engine

    calls = []
    helper = compile_ahead.Helper(subprocess.Popen([sys.executable, "-c",
                                                    "import time; time.sleep(60)"]))
    process = helper.process
    box = [helper]
    del helper
    monkeypatch.setattr(engine, "compiled_or_cached", lambda d: False)  # a cold cache
    monkeypatch.setattr(compile_ahead, "start", lambda model, nx: box.pop())
    monkeypatch.setattr(compile_ahead, "compile_step", lambda loop: calls.append(loop))

    def refuse(p, settings):
        raise ParameterError("sim.substeps: refused for the test")

    monkeypatch.setattr(engine, "choose_substeps", refuse)
    s = load_scenario("paper-08")
    with pytest.raises(ParameterError, match="refused for the test"):
        engine.simulate(s.plant, s.controller, s.sim)
    assert calls == []  # nothing compiled for a refused run
    monkeypatch.undo()
    import gc

    gc.collect()
    assert process.wait(timeout=10) is not None  # stopped, not left to sleep its 60 s
