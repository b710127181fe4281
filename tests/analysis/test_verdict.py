"""Task verdicts: runs that complete but fail the task say so (and ``--strict`` exits 1);
the paper's scenarios pass."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from flexarm.analysis.verdict import VERDICT_COLUMNS, run_verdict
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario, scenario_from_dict

SCRIPT = Path(sys.executable).with_name("flexarm")
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "flexarm"]

#: the controller believes the surface is at 25°; it is at 40°, beyond the reference's 30°
NO_CONTACT = {"name": "no-contact",
              "plant": {"environment": {"surface_angle_deg": 40.0}},
              "nominal": {"environment": {"surface_angle_deg": 25.0}}}
#: the issue's λ = 0.6 / F_d = 15 N / 20° scenario with the nominal surface left at 25°
PINNED = {"name": "pinned",
          "plant": {"environment": {"contact_ratio": 0.6, "surface_angle_deg": 20.0}},
          "nominal": {"environment": {"surface_angle_deg": 25.0}},
          "controller": {"desired_force": 15.0}}


def _failing() -> dict:
    paper = load_scenario("paper-08")
    return {
        "no-contact": scenario_from_dict(NO_CONTACT),
        "saturated": apply_overrides(paper, ["controller.feedforward='none'"]),
        "pinned": scenario_from_dict(PINNED),
    }


def _verdict(s):
    r = run_scenario(s)
    assert r.status == "completed", r.message  # numerically fine: only the task failed
    return run_verdict(s, r)


@pytest.fixture(scope="module")
def failing():
    return {name: _verdict(s) for name, s in _failing().items()}


def test_a_run_that_never_touches_the_surface_fails(failing):
    v = failing["no-contact"]
    assert not v.passed and not v.contact_made and v.contact_time_s is None
    assert not v.force_regulated                     # F_e = 0 against F_d = 20 N
    assert "never touched the surface" in v.failures


def test_a_run_saturated_most_of_the_time_fails(failing):
    v = failing["saturated"]
    assert not v.passed and not v.not_saturated
    assert v.time_saturated_s > 5.0                  # 8.69 s of 10 s
    assert not v.force_regulated                     # F_e(t_f) 109 N against 20 N


def test_a_run_with_the_estimate_pinned_at_a_bound_fails(failing):
    v = failing["pinned"]
    assert not v.passed and not v.lambda_off_bounds
    assert v.lambda_hat_final == pytest.approx(0.2)  # its lower bound
    assert v.contact_made and v.not_saturated        # it looks fine otherwise
    assert any("pinned at its bound 0.2" in f for f in v.failures)


@pytest.mark.parametrize("name", ["paper-08", "paper-07"])
def test_the_paper_scenarios_pass(name):
    v = _verdict(load_scenario(name))
    assert v.passed, v.failures
    assert v.force_basis == "last second" and v.force_error_max_N < 0.5   # 0.17, 0.33 N
    assert 2.9 < v.contact_time_s < 3.1
    assert set(v.columns()) == set(VERDICT_COLUMNS) and all(v.columns().values())


def _cli(*args, cwd):
    env = {**os.environ, "COLUMNS": "200"}
    return subprocess.run([*COMMAND, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=600)


@pytest.mark.parametrize("name", ["no-contact", "saturated", "pinned"])
def test_strict_exits_1_when_the_task_failed(name, tmp_path):
    data = {"no-contact": NO_CONTACT, "pinned": PINNED,
            "saturated": {"name": "saturated", "controller": {"feedforward": "none"}}}[name]
    path = tmp_path / f"{name}.toml"
    from flexarm.io.scenario import scenario_to_toml

    path.write_text(scenario_to_toml(scenario_from_dict(data)))
    plain = _cli("run", path, "--json", cwd=tmp_path)
    assert plain.returncode == 0, plain.stderr        # without --strict: a recorded outcome
    verdict = json.loads(plain.stdout)["verdict"]
    assert verdict["passed"] is False and verdict["failures"]
    strict = _cli("run", path, "--strict", cwd=tmp_path)
    assert strict.returncode == 1, strict.stderr
    assert "task: FAILED" in strict.stdout
    err = strict.stderr.strip()
    assert err.startswith("flexarm: task failed (--strict):") and "\n" not in err


def test_strict_passes_the_paper_scenario_and_results_carry_the_verdict(tmp_path):
    proc = _cli("run", "paper-08", "--strict", "-o", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "task: done (contact at 2.967 s" in proc.stdout
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["verdict"]["passed"] is True


def test_result_files_record_the_verdict(tmp_path):
    import xarray as xr

    from flexarm.io.results import write_netcdf

    s = scenario_from_dict(PINNED)
    path = write_netcdf(run_scenario(s), s, tmp_path / "run.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds.attrs["task"] == "failed"
        assert json.loads(ds.attrs["verdict"])["lambda_off_bounds"] is False
