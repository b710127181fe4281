"""The "compiling (first run only)" line: one stderr line with the time, only when the
kernel is not in numba's cache, only on a terminal (or with -v), never on stdout."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from flexarm.cli import app
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario

RUN = ["run", "paper-08", "--set", "sim.duration=5.0", "--json"]
LINE = "compiling the simulation kernel (first run only)… "


@pytest.fixture
def cold(monkeypatch):
    """The kernel looks uncached; compiling it is recorded (the real run still runs)."""
    from flexarm.sim import batch, compile_cache

    calls = []
    monkeypatch.setattr(compile_cache, "kernel_cached", lambda *a, **k: False)
    monkeypatch.setattr(batch, "compiled_or_cached", lambda entry: False)
    monkeypatch.setattr(compile_cache, "compile_kernel",
                        lambda plant, controller, settings, batch=False: calls.append(batch))
    return calls


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if LINE in line]


def test_verbose_says_it_once_on_stderr_with_the_time(cold):
    res = CliRunner().invoke(app, [*RUN, "-v"])
    assert res.exit_code == 0, res.output
    (line,) = _lines(res.stderr)
    assert line.startswith(LINE) and line.endswith(" s")
    float(line[len(LINE):-2])  # the elapsed seconds
    assert LINE not in res.stdout
    json.loads(res.stdout)  # --json stdout is still one object
    assert cold == [False]


@pytest.mark.parametrize("extra", [[], ["-v", "-q"]])
def test_silent_off_a_terminal_without_v_and_with_q(cold, extra):
    res = CliRunner().invoke(app, [*RUN, *extra])
    assert res.exit_code == 0, res.output
    assert not _lines(res.stderr) and cold == []


def test_on_a_terminal_without_v(cold, monkeypatch, capsys):
    from flexarm.cli._common import _compile_notice

    class Terminal:
        def __init__(self):
            self.text = ""

        def isatty(self):
            return True

        def write(self, s):
            self.text += s

        def flush(self):
            pass

    err = Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    s = load_scenario("paper-08")
    _compile_notice(s, batch=True)
    # a small batch, the lockstep kernel not cached: the per-variant kernel (choose_kernel)
    assert len(_lines(err.text)) == 1 and cold == ["reference"]


def test_large_study_announces_the_lockstep_kernel(cold):
    """A batch large enough to repay the lockstep kernel's compilation announces that one."""
    from flexarm.cli._common import _compile_notice
    from flexarm.sim import batch

    s = load_scenario("paper-08")
    runs = int(batch.LOCKSTEP_MIN_SIM_SECONDS / s.sim.duration)
    _compile_notice(s, batch=True, runs=runs, verbose=True)
    assert cold == ["lockstep"]


def test_sweep_announces_the_batch_kernel(cold, tmp_path):
    res = CliRunner().invoke(app, ["sweep", "paper-08", "--set", "sim.duration=5.0", "-g",
                                   "plant.link.tip_mass=-5%,+5%", "-v", "-q", "--json",
                                   "-o", str(tmp_path / "sweep")])
    assert res.exit_code == 0, res.output
    assert cold == []  # -q wins
    res = CliRunner().invoke(app, ["mc", "paper-08", "--set", "sim.duration=5.0", "-d",
                                   "plant.link.tip_mass=rel(5%)", "-n", "2", "-v", "--json",
                                   "-o", str(tmp_path / "mc")])
    assert res.exit_code == 0, res.output
    assert cold == ["reference"] and len(_lines(res.stderr)) == 1


_PROBE = ("import sys; from flexarm.io.scenario import load_scenario; "
          "from flexarm.sim.compile_cache import kernel_cached; s = load_scenario('paper-08'); "
          "print(kernel_cached(s.plant, s.controller))")


@pytest.mark.parametrize("fresh", [True, False])
def test_cold_cache_is_told_from_the_index_files(tmp_path, fresh):
    if not fresh:  # the session's cache holds the kernel once it ran
        run_scenario(apply_overrides(load_scenario("paper-08"), ["sim.duration=5.0"]))
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)
    if fresh:
        env["FLEXARM_CACHE_DIR"] = str(tmp_path / "cache")
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ("False" if fresh else "True")


@pytest.mark.slow
def test_first_run_on_a_terminal_with_a_fresh_cache(tmp_path):
    """End to end: a fresh cache, stderr a pseudo-terminal: the line once, then never."""
    import pty

    env = {**os.environ, "FLEXARM_CACHE_DIR": str(tmp_path / "cache"), "COLUMNS": "200"}
    env.pop("NUMBA_CACHE_DIR", None)
    texts = []
    for _ in range(2):
        master, slave = pty.openpty()
        proc = subprocess.Popen([sys.executable, "-m", "flexarm", *RUN], stdout=subprocess.PIPE,
                                stderr=slave, env=env)
        os.close(slave)
        err = b""
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:
                break
            if not chunk:
                break
            err += chunk
        out, _ = proc.communicate(timeout=600)
        os.close(master)
        assert proc.returncode == 0, err
        json.loads(out)
        texts.append(err.decode())
    (line,) = _lines(texts[0])
    assert float(line.split(LINE)[1].split(" s")[0]) > 1.0  # a real compilation
    assert not _lines(texts[1])
