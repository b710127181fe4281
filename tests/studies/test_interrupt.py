"""A study killed with SIGKILL half-way and started again ends with the same table.

A real ``python -m flexarm mc …`` process is killed once some chunks are on
disk; the same command then finishes the rest without touching the finished part
files, and the final ``runs.parquet`` equals an uninterrupted in-process run's exactly.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pandas as pd

from flexarm.studies.montecarlo import mc_plan
from flexarm.studies.runner import run_plan

SAMPLES, CHUNK, SEED = 240, 3, 7
DIST = "plant.link.tip_mass=rel(25%)"


def _command(out):
    return [sys.executable, "-m", "flexarm", "mc", "paper-08", "--dist", DIST,
            "--samples", str(SAMPLES), "--seed", str(SEED), "--chunk-size", str(CHUNK),
            "--set", "sim.duration=5.0", "-o", str(out), "-q"]


def test_killed_study_resumes_to_the_uninterrupted_table(tmp_path, short_base):
    out = tmp_path / "mc"
    n_chunks = SAMPLES // CHUNK
    parts_dir = out / "parts"
    deadline = time.monotonic() + 240
    with subprocess.Popen(_command(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        try:
            while time.monotonic() < deadline and proc.poll() is None:
                if parts_dir.is_dir() and len(list(parts_dir.glob("part-*.parquet"))) >= 3:
                    break
                time.sleep(0.002)
            os.kill(proc.pid, signal.SIGKILL)
        finally:
            proc.wait(timeout=60)
        err = proc.stderr.read().decode()
    assert proc.returncode == -signal.SIGKILL, err
    done = sorted(parts_dir.glob("part-*.parquet"))
    assert 3 <= len(done) < n_chunks, "the study finished before it could be killed"
    assert not (out / "runs.parquet").exists()
    stamps = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in done}

    again = subprocess.run(_command(out), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{len(done)} chunks found done" in " ".join(again.stdout.split())
    for p in done:
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamps[p.name]  # not redone
    assert len(list(parts_dir.glob("part-*.parquet"))) == n_chunks

    plan = mc_plan(short_base, [DIST], samples=SAMPLES, seed=SEED, chunk_size=CHUNK)
    reference = run_plan(plan).table
    resumed = pd.read_parquet(out / "runs.parquet")
    pd.testing.assert_frame_equal(resumed, reference, check_exact=True)
