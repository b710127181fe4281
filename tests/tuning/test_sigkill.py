"""Kill a real ``flexarm tune`` process (SIGKILL) mid-study and rerun the same command: the
study continues, no completed trial is lost or run again, the best value never gets worse."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

pytest.importorskip("optuna")
pytest.importorskip("cmaes")

N_TRIALS = 30
KILL_AFTER = 4   # completed trials seen before the kill


def _command(out):
    return [sys.executable, "-m", "flexarm", "tune", "paper-08", "--set", "sim.duration=5.0",
            "-p", "controller.k_s=0.01:10:log", "-p", "controller.k0=0.2:20:log",
            "--corners", "payload-motor", "-n", str(N_TRIALS), "-o", str(out), "-q", "--json"]


def _n_complete(db) -> int:
    if not db.is_file():
        return 0
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5) as c:
            return c.execute("select count(*) from trials where state = 'COMPLETE'").fetchone()[0]
    except sqlite3.OperationalError:  # the tables are not created yet, or a write is going on
        return 0


def _trials(out):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{out / 'tune.db'}")
    (summary,) = optuna.study.get_all_study_summaries(storage)
    study = optuna.load_study(study_name=summary.study_name, storage=storage)
    return study.get_trials()


@pytest.mark.slow
def test_sigkill_mid_study_then_the_same_command_continues(tmp_path):
    from optuna.trial import TrialState

    out = tmp_path / "tune"
    db = out / "tune.db"
    log = tmp_path / "first.stderr"
    with log.open("wb") as err:
        proc = subprocess.Popen(_command(out), stdout=subprocess.DEVNULL, stderr=err,
                                start_new_session=True)
    try:
        deadline = time.monotonic() + 600
        while _n_complete(db) < KILL_AFTER:
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "no trials completed in 600 s"
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    before = {t.number: t for t in _trials(out) if t.state == TrialState.COMPLETE}
    assert KILL_AFTER <= len(before) < N_TRIALS   # killed mid-study
    best_before = min(t.value for t in before.values())

    again = subprocess.run(_command(out), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    summary = json.loads(again.stdout)
    trials = _trials(out)
    done = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(done) == N_TRIALS == summary["n_trials"]
    for n, t in before.items():            # every completed trial kept, untouched
        same = next(x for x in done if x.number == n)
        assert (same.params, same.value, same.datetime_complete) == \
            (t.params, t.value, t.datetime_complete)
    assert len({t.number for t in trials}) == len(trials)
    # none run again: the resumed process ran only the missing ones, new points, numbered
    # after the kill
    new = [t for t in done if t.number not in before]
    assert len(new) == N_TRIALS - len(before) and min(t.number for t in new) > max(before)
    old_points = {tuple(sorted(t.params.items())) for t in before.values()}
    assert not [t for t in new if tuple(sorted(t.params.items())) in old_points]
    # a trial running at the kill is marked failed, never completed later
    assert all(t.state in (TrialState.COMPLETE, TrialState.FAIL) for t in trials)
    assert len(trials) - len(done) <= 1
    assert [bool(t.user_attrs.get("baseline")) for t in done].count(True) == 1
    assert summary["best_value"] <= best_before
