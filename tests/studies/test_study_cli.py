"""The ``study``, ``sweep`` and ``mc`` commands on a throwaway app built by ``register``."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import typer
from typer.testing import CliRunner

from flexarm.cli.studies import register

SHORT = ["--set", "sim.duration=5.0"]


@pytest.fixture(scope="module")
def app():
    a = typer.Typer(pretty_exceptions_enable=False)
    register(a)
    return a


@pytest.fixture(scope="module")
def cli(app):
    runner = CliRunner()

    def invoke(*args):
        return runner.invoke(app, [str(a) for a in args])
    return invoke


def test_commands_are_registered(app):
    assert {c.name for c in app.registered_commands} == {"study", "sweep", "mc"}


def test_study_prints_claims_and_writes_figure_and_table(cli, tmp_path):
    r = cli("study", "payload", "--duration", "5", "-o", tmp_path)
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())
    assert "§6.3" in text and "not supported" in text and "not reproduced" in text
    assert (tmp_path / "fig11.png").stat().st_size > 10_000
    table = pd.read_parquet(tmp_path / "runs.parquet")
    assert len(table) == 5


def test_sweep_json_and_resume(cli, tmp_path):
    args = ("sweep", "paper-08", "--grid", "plant.link.tip_mass=-10%,+10%", "--grid",
            "controller.observer=true,false", *SHORT, "-o", tmp_path, "--json")
    r = cli(*args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    assert out["summary"]["n_runs"] == 4 and out["kind"] == "sweep"
    again = cli(*args[:-1], "-q")
    assert again.exit_code == 0 and "1 chunks found done, 0 computed" in again.output


def test_mc_replay_matches_the_table(cli, tmp_path):
    args = ("mc", "paper-08", "--dist", "plant.motor.inertia=rel(10%)", "--samples", 4,
            "--seed", 42, *SHORT)
    r = cli(*args, "-o", tmp_path, "-q")
    assert r.exit_code == 0, r.output
    table = pd.read_parquet(tmp_path / "runs.parquet")
    rep = cli(*args, "--replay", 2)
    assert rep.exit_code == 0, rep.output
    row = json.loads(rep.output)
    want = table[table["sample"] == 2].iloc[0]
    assert row["plant.motor.inertia"] == want["plant.motor.inertia"]
    assert row["e_f_N"] == want["e_f_N"] and row["rmsv_V"] == want["rmsv_V"]


@pytest.mark.parametrize("args, fragment", [
    (("study", "weight"), "valid studies are environment"),
    (("mc", "paper-08", "--dist", "plant.link.tip_mas=rel(5%)"), "unknown key 'tip_mas'"),
    (("mc", "paper-08", "--dist", "plant.link.tip_mass=uniform(2,1)"), "a < b"),
    (("sweep", "paper-08", "--grid", "plant.link.tip_mass"), "expected key.path=v1,v2"),
    (("sweep", "nope", "--grid", "plant.link.tip_mass=1"), "unknown scenario 'nope'"),
    (("mc", "paper-08", "--dist", "plant.link.tip_mass=rel(5%)", "--samples", "2",
      "--scheduler", "bogus::", *SHORT), "cannot connect to a Dask scheduler"),
])
def test_bad_input_exits_2_with_one_line(cli, args, fragment, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default output directory is relative
    r = cli(*args)
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("flexarm: error:")
    assert fragment in lines[0]
    assert not (tmp_path / "flexarm-out").exists()  # bad input leaves no files behind


def test_no_progress_bar_when_stdout_is_not_a_terminal(cli, tmp_path):
    r = cli("mc", "paper-08", "--dist", "plant.link.tip_mass=rel(5%)", "--samples", 3,
            "--chunk-size", 1, *SHORT, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    # the bar's columns ("3/3 runs", "… runs/s", "left") are absent
    assert "3/3" not in r.output and "runs/s" not in r.output and " left" not in r.output
    assert "worst by rmse" in r.output  # the summary is printed


def test_study_set_and_scenario_run_that_design(cli, tmp_path):
    """--set (as `flexarm run --set`) and --scenario FILE change the design every run starts
    from: the nominal row is the single run of that design."""
    from flexarm.io.scenario import (apply_overrides, load_scenario, run_scenario,
                                     scenario_metrics, scenario_to_toml)

    sets = ["controller.k_s=0.5", "controller.eta2=2.0"]
    r = cli("study", "payload", "--duration", "5", *(x for s in sets for x in ("--set", s)),
            "-o", tmp_path / "set", "--json")
    assert r.exit_code == 0, r.output
    assert any("controller.k_s=0.5" in n for n in json.loads(r.output)["notes"])
    design = apply_overrides(load_scenario("paper-08"), [*sets, "sim.duration=5.0"])
    single = scenario_metrics(design, run_scenario(design))
    table = pd.read_parquet(tmp_path / "set" / "runs.parquet").set_index("label")
    assert table.loc["nominal", "e_p_deg"] == pytest.approx(single.e_p_deg, rel=1e-12)
    plain = cli("study", "payload", "--duration", "5", "-o", tmp_path / "plain", "-q")
    assert plain.exit_code == 0, plain.output
    other = pd.read_parquet(tmp_path / "plain" / "runs.parquet").set_index("label")
    assert other.loc["nominal", "e_p_deg"] != table.loc["nominal", "e_p_deg"]
    best = tmp_path / "best.toml"
    best.write_text(scenario_to_toml(apply_overrides(load_scenario("paper-08"), sets)))
    f = cli("study", "payload", "--duration", "5", "--scenario", best, "-o", tmp_path / "f",
            "-q")
    assert f.exit_code == 0, f.output
    again = pd.read_parquet(tmp_path / "f" / "runs.parquet").set_index("label")
    assert again["e_p_deg"].to_dict() == table["e_p_deg"].to_dict()


@pytest.mark.parametrize("bad", ["controller.nope=1", "controller.k_s=-1", "k_s"])
def test_study_set_errors_as_run_does(tmp_path, bad):
    from flexarm.cli import app as flexarm_app

    runner = CliRunner()
    study = runner.invoke(flexarm_app, ["study", "payload", "--set", bad, "-o", tmp_path / "x"])
    run = runner.invoke(flexarm_app, ["run", "paper-08", "--set", bad])
    assert study.exit_code == run.exit_code == 2
    assert study.stderr.strip() == run.stderr.strip()
    assert len(study.stderr.strip().splitlines()) == 1 and not (tmp_path / "x").exists()
