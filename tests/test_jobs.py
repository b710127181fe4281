"""flexarm's jobs from Python (flexarm.run, sweep, monte_carlo, study, compare): the same
numbers as the command line in a subprocess (the user's two doors)."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

import flexarm
from flexarm.errors import ParameterError

SHORT = {"sim.duration": 5.0}


def _cli(*args, cwd=None):
    out = subprocess.run([sys.executable, "-m", "flexarm", *args], capture_output=True,
                         text=True, timeout=900, cwd=cwd)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_run_metrics_are_the_cli_json():
    r = flexarm.run("paper-08", SHORT)
    cli = json.loads(_cli("run", "paper-08", "--set", "sim.duration=5.0", "--json"))
    assert r.metrics == cli  # every key, every number (JSON floats round-trip exactly)
    assert r.metrics["e_p_deg"] == cli["e_p_deg"]
    assert r.verdict.to_dict() == cli["verdict"] and r.scenario.sim.duration == 5.0
    assert r.status == "completed" and r.signals["contact_force"].shape == r.t.shape


def test_monte_carlo_is_the_cli_table(tmp_path):
    table = flexarm.monte_carlo("paper-08", dist={"plant.link.tip_mass": "rel(5%)"},
                                samples=8, seed=1, overrides=SHORT, progress=False)
    _cli("mc", "paper-08", "--dist", "plant.link.tip_mass=rel(5%)", "-n", "8", "--seed", "1",
         "--set", "sim.duration=5.0", "-o", str(tmp_path / "mc"), "-q")
    cli = pd.read_parquet(tmp_path / "mc" / "runs.parquet")
    assert len(table) == 8
    pd.testing.assert_frame_equal(table, cli, check_exact=True)
    assert table.attrs["study"] == "mc" and table.attrs["config"]["seed"] == 1
    assert table.attrs["summary"]["n_runs"] == 8


def test_sweep_is_the_cli_table(tmp_path):
    table = flexarm.sweep("paper-08", grid={"controller.desired_force": [15.0, 20.0],
                                            "plant.environment.contact_ratio": [0.6, 0.8]},
                          overrides=SHORT, progress=False)
    _cli("sweep", "paper-08", "--grid", "controller.desired_force=15.0,20.0",
         "--grid", "plant.environment.contact_ratio=0.6,0.8", "--set", "sim.duration=5.0",
         "-o", str(tmp_path / "sw"), "-q")
    cli = pd.read_parquet(tmp_path / "sw" / "runs.parquet")
    pd.testing.assert_frame_equal(table, cli, check_exact=True)
    assert len(table) == 4


def test_study_and_compare_return_their_objects():
    report = flexarm.study("observer", duration=5.0, progress=False)
    assert report.claims and all(c.section for c in report.claims) and len(report.table) == 2
    one = flexarm.run("paper-08", SHORT)
    comparison = flexarm.compare("paper-08", ["apidsmc"], overrides=SHORT, progress=False)
    t = comparison.table()
    row = t[(t.controller == "apidsmc") & (t.run == "as given")].iloc[0]
    assert row["e_p_deg"] == one.metrics["e_p_deg"] and row["status"] == "completed"


def test_stability_is_the_cli_json():
    check = flexarm.stability("paper-08", SHORT)
    cli = json.loads(_cli("stability", "paper-08", "--set", "sim.duration=5.0", "--json"))
    assert check.report.to_dict() == cli
    assert check.figure().axes and check.result.status == "completed"


def test_overrides_and_scenarios_are_checked():
    with pytest.raises(ParameterError, match=r"overrides\['sim.duration'\] = \[5\]"):
        flexarm.run("paper-08", {"sim.duration": [5]})
    with pytest.raises(ParameterError, match="scenario = 3"):
        flexarm.run(3)
    with pytest.raises(ParameterError, match=r"sim\.duratoin"):
        flexarm.run("paper-08", {"sim.duratoin": 5.0})
    s = flexarm.load_scenario("paper-08")
    assert flexarm.jobs.scenario_of(s, ["sim.duration=5.0"]).sim.duration == 5.0


def test_tune_is_the_cli_study(tmp_path):
    pytest.importorskip("optuna")
    timing = ("trials_wall_s", "trials_compute_s")
    t = flexarm.tune("paper-08", {"controller.k0": (10.0, 400.0)}, overrides=SHORT, trials=3,
                     seed=2, progress=False)
    cli = json.loads(_cli("tune", "paper-08", "-p", "controller.k0=10.0:400.0", "-n", "3",
                          "--seed", "2", "--set", "sim.duration=5.0", "-o", str(tmp_path / "T"),
                          "--json", "-q"))
    assert {k: v for k, v in t.summary.items() if k not in timing} == \
        {k: v for k, v in cli.items() if k not in timing}
    assert t.summary["n_trials"] == 3 and len(t.trials) == 3 and t.directory is None
    disk = pd.read_parquet(tmp_path / "T" / "trials.parquet")
    pd.testing.assert_frame_equal(t.trials.drop(columns="duration_s"),
                                  disk.drop(columns="duration_s"), check_exact=True)
    assert t.best.controller.k0 == t.best_params["controller.k0"]
    assert set(t.figures()) == {"convergence", "pareto"}
    kept = flexarm.tune("paper-08", ["controller.k0=10.0:400.0"], overrides=SHORT, trials=3,
                        seed=2, progress=False, directory=tmp_path / "py")
    assert kept.best_value == t.best_value and (tmp_path / "py" / "best.toml") in kept.written
    with pytest.raises(ParameterError, match=r"params\['controller.k0'\] = 5"):
        flexarm.tune("paper-08", {"controller.k0": 5})
