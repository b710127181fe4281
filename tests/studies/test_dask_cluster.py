"""Studies on Dask as users run them: the CLI in a subprocess, against ``--scheduler local``
and against a scheduler and workers started as separate ``dask scheduler`` / ``dask worker``
processes on 127.0.0.1. No test here holds a client of its own: a default client in the test
process once hid that the runner needed one (``No clients found`` for every user).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from flexarm.studies.montecarlo import mc_plan
from flexarm.studies.runner import run_plan

distributed = pytest.importorskip("distributed")

DISTS = ["plant.link.tip_mass=rel(30%)", "plant.motor.viscous_friction=rel(15%)"]
_BIN = Path(sys.executable).parent
FLEXARM = [str(_BIN / "flexarm")] if (_BIN / "flexarm").exists() else [sys.executable, "-m",
                                                                      "flexarm"]
DASK = [str(_BIN / "dask")] if (_BIN / "dask").exists() else [sys.executable, "-m", "dask"]
LOCALHOST = "127.0.0.1"


def _mc_args(out, n, chunk, *extra):
    return ["mc", "paper-08", *(a for d in DISTS for a in ("--dist", d)), "-n", str(n),
            "--seed", "5", "--chunk-size", str(chunk), "--set", "sim.duration=5", "-q",
            "-o", str(out), *extra]


def _in_process(short_base, n, chunk):
    """The same Monte Carlo run here, in process, without Dask: the reference table."""
    plan = mc_plan(short_base, DISTS, samples=n, seed=5, chunk_size=chunk)
    return run_plan(plan).table


def _flexarm(*args, timeout=900):
    return subprocess.run([*FLEXARM, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "COLUMNS": "200"})


class Cluster:
    """A ``dask scheduler`` and ``dask worker`` processes, each in its own process group
    (so a worker's whole tree — nanny and worker — can be killed), stopped by their ids."""

    def __init__(self, tmp: Path, workers: int, worker_env: dict | None = None):
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        file = tmp / "scheduler.json"
        self._start("scheduler", [*DASK, "scheduler", "--host", LOCALHOST, "--port", "0",
                                  "--no-dashboard", "--scheduler-file", str(file)])
        deadline = time.monotonic() + 120
        while not file.is_file():
            self._alive_or_fail(deadline)
            time.sleep(0.1)
        import json

        while True:  # the file is written whole, but be safe against a partial read
            try:
                self.address = json.loads(file.read_text())["address"]
                break
            except ValueError:
                time.sleep(0.1)
        for i in range(workers):
            p = self._start(f"worker{i}", [*DASK, "worker", self.address, "--nthreads", "1",
                                           "--nworkers", "1", "--host", LOCALHOST,
                                           "--no-dashboard", "--name", f"w{i}"],
                            env=worker_env)
            self.workers.append(p)
        for i in range(workers):  # registered with the scheduler, read off their own logs
            log = tmp / f"worker{i}.err"
            while "Registered to" not in log.read_text(errors="replace"):
                self._alive_or_fail(deadline)
                time.sleep(0.1)

    def _start(self, name, cmd, env=None):
        err = open(self.tmp / f"{name}.err", "w")  # closed in stop()
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, start_new_session=True,
                             env={**os.environ, **(env or {})})
        p.log = err
        self.procs.append(p)
        return p

    def _alive_or_fail(self, deadline):
        for p in self.procs:
            if p.poll() is not None:
                raise RuntimeError(f"{p.args[:2]} exited ({p.returncode}): "
                                   f"{Path(p.log.name).read_text()[-2000:]}")
        if time.monotonic() > deadline:
            raise RuntimeError("the dask cluster did not start in 120 s")

    def kill_tree(self, p: subprocess.Popen) -> None:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)

    def stop(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                    p.wait(timeout=20)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait(timeout=20)
            p.log.close()


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path, workers=2)
    yield c
    c.stop()


def _no_client_here():
    with pytest.raises(ValueError, match="No clients found"):
        distributed.default_client()


def _whole(directory: Path):
    """Every file of a finished study directory is whole: no temporary file left over."""
    leftovers = [p.name for p in directory.rglob("*.tmp")]  # flexarm._atomic's temporaries
    assert not leftovers, leftovers
    for part in (directory / "parts").glob("part-*.parquet"):
        assert part.with_suffix(".json").is_file()


def test_cli_local_cluster_equals_in_process(short_base, tmp_path):
    """``flexarm mc --scheduler local`` (a LocalCluster of worker processes made by the CLI)
    writes the in-process table exactly."""
    _no_client_here()
    r = _flexarm(*_mc_args(tmp_path / "mc", 12, 3, "--scheduler", "local", "--workers", "2"))
    assert r.returncode == 0, r.stderr
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "mc" / "runs.parquet"),
                                  _in_process(short_base, 12, 3), check_exact=True)
    _whole(tmp_path / "mc")


def test_cli_on_separate_cluster_processes(short_base, cluster, tmp_path):
    """``--scheduler tcp://…`` of a scheduler and two workers that are processes of their own."""
    assert cluster.address.startswith(f"tcp://{LOCALHOST}:")
    r = _flexarm(*_mc_args(tmp_path / "mc", 12, 3, "--scheduler", cluster.address))
    assert r.returncode == 0, r.stderr
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "mc" / "runs.parquet"),
                                  _in_process(short_base, 12, 3), check_exact=True)
    _whole(tmp_path / "mc")


def test_python_api_on_cluster_traces_and_no_default_client(short_base, cluster):
    """``run_plan(plan, scheduler=ADDRESS)`` from Python (a notebook's way): the table and the
    traces equal the local run's, and the process is left without a default client."""
    from flexarm.studies.sweep import sweep_plan

    plan = sweep_plan(short_base, ["controller.observer=true,false"], traces=True,
                      chunk_size=1)
    local = run_plan(plan)
    remote = run_plan(plan, scheduler=cluster.address)
    pd.testing.assert_frame_equal(remote.table, local.table, check_exact=True)
    assert remote.traces.equals(local.traces)
    _no_client_here()


def test_lost_worker_study_completes_identical(short_base, cluster, tmp_path):
    """One worker's whole process tree killed while the study runs: the other worker finishes
    it, and the table is the in-process one, every file whole."""
    out = tmp_path / "mc"
    n, chunk = 600, 10
    cmd = [*FLEXARM, *_mc_args(out, n, chunk, "--scheduler", cluster.address)]
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as p:
        deadline = time.monotonic() + 600
        while not list((out / "parts").glob("part-*.parquet")):  # running: a part is done
            assert p.poll() is None, p.stderr.read()
            assert time.monotonic() < deadline, "no part written in 600 s"
            time.sleep(0.02)
        done_at_kill = len(list((out / "parts").glob("part-*.parquet")))
        assert not (out / "runs.parquet").exists()
        cluster.kill_tree(cluster.workers[0])
        _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    assert done_at_kill < n // chunk  # the kill came mid-run
    assert cluster.workers[0].poll() is not None and cluster.workers[1].poll() is None
    pd.testing.assert_frame_equal(pd.read_parquet(out / "runs.parquet"),
                                  _in_process(short_base, n, chunk), check_exact=True)
    _whole(out)


def test_worker_with_other_flexarm_version_refused(tmp_path):
    """A worker whose installed flexarm is another version (faked: a dist-info of 9.9.9 first
    on its path) is refused before anything runs, in one line naming it and both versions."""
    from flexarm import __version__

    fake = tmp_path / "fake"
    (fake / "flexarm-9.9.9.dist-info").mkdir(parents=True)
    (fake / "flexarm-9.9.9.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: flexarm\nVersion: 9.9.9\n")
    c = Cluster(tmp_path, workers=1, worker_env={"PYTHONPATH": str(fake)})
    try:
        r = _flexarm(*_mc_args(tmp_path / "mc", 4, 2, "--scheduler", c.address), timeout=300)
    finally:
        c.stop()
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Dask worker tcp://127.0.0.1:" in lines[0]
    assert "flexarm 9.9.9" in lines[0] and f"flexarm {__version__}" in lines[0]
    assert not (tmp_path / "mc").exists()  # refused before the study's files


def test_failed_connect_leaves_dask_config_alone(short_base):
    """A scheduler that cannot be reached is bad input, and changes nothing in the process:
    a later dask computation (xarray writing a study's traces) still runs where it did."""
    import dask

    from flexarm.errors import ParameterError

    plan = mc_plan(short_base, DISTS, samples=2, seed=1, chunk_size=2)
    before = dask.config.get("scheduler", None)
    with pytest.raises(ParameterError, match="cannot connect to a Dask scheduler"):
        run_plan(plan, scheduler="bogus::")
    assert dask.config.get("scheduler", None) == before


def test_failed_connect_leaves_no_client_behind():
    """The client that failed to connect is closed at once: the process exits cleanly, with
    nothing on stderr (it used to wait 40 s at exit for a stopped event loop, then print a
    TimeoutError from Client.__del__)."""
    code = ("from flexarm.errors import ParameterError\n"
            "from flexarm.studies.runner import _connect\n"
            "try:\n    _connect('bogus::', None)\n"
            "except ParameterError as exc:\n    print(exc)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "cannot connect to a Dask scheduler" in r.stdout
    assert r.stderr == ""
