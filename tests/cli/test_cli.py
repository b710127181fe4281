"""The command line through the real console script: happy paths, bad input, exit codes.

Every CLI subprocess costs about a second (interpreter, numba cache), so one run is shared
by several tests (module-scoped fixtures) and the heavy commands run once each.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from flexarm.io.scenario import list_scenarios, load_scenario, scenario_from_dict

SCRIPT = Path(sys.executable).with_name("flexarm")
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "flexarm"]
RUN_KEYS = ("e_p_deg", "e_f_N", "rmse", "rmsv_V", "u_max_V", "force_final_N",
            "lambda_hat_final", "t_contact_s", "n_separations", "status")
SHORT = ["--set", "sim.duration=6.0"]  # still past t_p = 4.5 s: every metric is defined


def flexarm(*args, cwd=None, env=None) -> subprocess.CompletedProcess:
    full_env = {**os.environ, "COLUMNS": "200", **(env or {})}
    return subprocess.run([*COMMAND, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=full_env, timeout=600)


def assert_one_line_error(proc, code: int, *needles: str):
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    err = proc.stderr.strip()
    assert err.startswith("flexarm: "), err
    assert "\n" not in err, f"error is not one line:\n{err}"
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)


def listing(directory: Path) -> list[str]:
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*"))


# --------------------------------------------------------------------------- fast paths
def test_version_answers_fast_and_imports_nothing_heavy():
    proc = flexarm("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("flexarm "), proc
    probe = ("import sys, flexarm.cli; "
             "print(','.join(m for m in ('numba', 'matplotlib', 'xarray', 'scipy', 'pandas', "
             "'h5netcdf', 'flexarm.sim', 'flexarm.figures.runs') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "", f"import flexarm.cli imported: {out}"


def test_versions_lists_the_environment():
    proc = flexarm("versions", "--json")
    assert proc.returncode == 0, proc.stderr
    v = json.loads(proc.stdout)
    for key in ("python", "platform", "flexarm", "numpy", "scipy", "numba", "pydantic",
                "xarray", "h5netcdf", "matplotlib"):
        assert v[key], key
    assert v["numpy"] != "not installed"


def test_list_names_every_shipped_scenario_and_the_studies():
    proc = flexarm("list")
    assert proc.returncode == 0, proc.stderr
    for name in list_scenarios():
        assert name in proc.stdout
    assert "studies" in proc.stdout  # the studies, or why they are not available


def test_show_loads_back_to_the_identical_scenario(tmp_path):
    proc = flexarm("show", "paper-07-no-do", "--set", "plant.friction.coulomb_torque=1.25")
    assert proc.returncode == 0, proc.stderr
    path = tmp_path / "shown.toml"
    path.write_text(proc.stdout)
    original = load_scenario("paper-07-no-do")
    again = load_scenario(path)
    assert again.plant.friction.coulomb_torque == 1.25
    # a --set of the plant edits the design: the controller's model follows (no mismatch)
    assert again.controller.nominal == again.plant
    assert again.model_copy(update={"plant": original.plant, "controller": original.controller}
                            ) == original
    assert scenario_from_dict(tomllib.loads(proc.stdout)) == again


def test_validate_accepts_good_files(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text('name = "good"\n[plant.environment]\ncontact_ratio = 0.75\n'
                    "surface_angle_deg = 24.0\n")
    proc = flexarm("validate", good, "paper-08")
    assert proc.returncode == 0, proc.stderr
    assert "ok: " in proc.stdout and "good" in proc.stdout


BAD_FILES = {
    "unknown-key": ('name = "x"\n[plant.environment]\ncontact_ratio = 0.8\ncolour = "red"\n',
                    ("plant.environment.colour", "unknown key", "line 4")),
    "nan": ('name = "x"\n\n[controller]\ndesired_force = nan\n',
            ("controller.desired_force = nan", "finite", "line 4")),
    "lambda-1.2": ('name = "x"\n[plant.environment]\ncontact_ratio = 1.2\n',
                   ("plant.environment.contact_ratio = 1.2", "valid range", "line 3")),
    "wrong-type": ('name = "x"\n[sim]\nduration = "ten"\n',
                   ("sim.duration = 'ten'", "line 3")),
    "not-toml": ('name = "x"\n[sim\n', ("not valid TOML", "line 2")),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_validate_rejects_bad_files_with_one_line_and_exit_2(tmp_path, case):
    text, needles = BAD_FILES[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    assert_one_line_error(flexarm("validate", path), 2, str(path), *needles)


def test_missing_file_and_unknown_scenario_exit_2(tmp_path):
    assert_one_line_error(flexarm("run", tmp_path / "nope.toml"), 2, "does not exist")
    assert_one_line_error(flexarm("show", "no-such-scenario"), 2, "unknown scenario")


def test_verbose_shows_the_traceback(tmp_path):
    proc = flexarm("-v", "show", "no-such-scenario")
    assert proc.returncode == 2
    assert "Traceback" in proc.stderr


def test_bad_set_exit_2():
    proc = flexarm("show", "paper-08", "--set", "plant.environment.contact_ratio=1.2")
    assert_one_line_error(proc, 2, "contact_ratio = 1.2")


@pytest.mark.parametrize("command", [("run", "paper-08", "-o", "figs"),
                                     ("run", "paper-08", "-o", "run.nc"),
                                     ("run", "paper-08", "--csv", "run.csv"),
                                     ("report", "--quick", "-o", "report")])
def test_unwritable_output_exit_2_and_nothing_written(tmp_path, command):
    blocker = tmp_path / "a-file"  # a file where a directory should be: unwritable even as root
    blocker.write_text("not a directory")
    before = listing(tmp_path)
    start = time.perf_counter()
    proc = flexarm(*command[:-1], blocker / command[-1])
    assert_one_line_error(proc, 2, "cannot write output", str(blocker))
    assert listing(tmp_path) == before
    assert time.perf_counter() - start < 60  # refused before any simulation ran


# --------------------------------------------------------------------------- one run, many checks
@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """``flexarm run paper-08 --json -o run.nc --csv run.csv`` (6 s), then ``replay``."""
    d = tmp_path_factory.mktemp("run")
    proc = flexarm("run", "paper-08", *SHORT, "--json", "-o", d / "run.nc", "--csv", d / "run.csv")
    replay = flexarm("replay", d / "run.nc")
    return d, proc, replay


def test_run_json_has_the_documented_keys(recorded):
    _, proc, _ = recorded
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    for key in RUN_KEYS:
        assert key in record, key
    assert record["status"] == "completed"
    assert record["scenario"] == "paper-08"
    assert 2.9 < record["t_contact_s"] < 3.1


def test_run_writes_netcdf_with_provenance_and_csv(recorded):
    import xarray as xr

    d, _, _ = recorded
    assert sorted(p.name for p in d.iterdir()) == ["run.csv", "run.nc"]  # no temp files left
    with xr.open_dataset(d / "run.nc", engine="h5netcdf") as ds:
        assert ds.sizes["time"] == 6001
        assert ds.attrs["command"].startswith("flexarm run paper-08")
        assert "sim.duration=6.0" in ds.attrs["command"]
        toml_text = ds.attrs["scenario_toml"]
    s = scenario_from_dict(tomllib.loads(toml_text))
    assert s.sim.duration == 6.0 and s.name == "paper-08"
    header = (d / "run.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],motor_angle [rad]")


def test_replay_reproduces_every_signal_exactly(recorded):
    _, _, replay = recorded
    assert replay.returncode == 0, replay.stderr
    assert "identical" in replay.stdout


def test_replay_of_a_tampered_file_exits_1(recorded, tmp_path):
    import h5py

    d, _, _ = recorded
    tampered = tmp_path / "tampered.nc"
    shutil.copy(d / "run.nc", tampered)
    with h5py.File(tampered, "r+") as f:
        f["contact_force"][3000] += 1e-9
    proc = flexarm("replay", tampered)
    assert proc.returncode == 1
    assert "contact_force" in proc.stderr and "differs" in proc.stderr


def test_replay_of_a_non_result_file_exits_2(tmp_path):
    path = tmp_path / "x.nc"
    path.write_bytes(b"not netcdf")
    assert_one_line_error(flexarm("replay", path), 2, "not a NetCDF result file")


def test_run_with_set_into_a_figure_directory(tmp_path):
    out = tmp_path / "figs"
    proc = flexarm("run", "paper-07", "--set", "sim.duration=5.0", "--set",
                   "controller.observer=false", "-o", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["fig7.png", "fig8.png", "fig9.png",
                                                     "metrics.json", "scenario.toml"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["observer"] is False and metrics["contact_ratio"] == 0.7
    assert metrics["provenance"]["flexarm_version"]
    assert load_scenario(out / "scenario.toml").sim.duration == 5.0
    assert "APIDSMC" not in proc.stdout  # --quiet drops the description line


def test_table3_json_pairs_the_paper_with_ours():
    proc = flexarm("table3", "--json")
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    assert record["paper"]["with_do"]["rmsv_V"] == pytest.approx(1.8618)
    for lam in ("lambda=0.8", "lambda=0.7"):
        for key in ("with_do", "without_do"):
            assert record["ours"][lam][key]["status"] == "completed"
            assert record["ours"][lam][key]["rmsv_V"] > 0


def test_a_diverged_run_exits_1_keeps_its_record_and_replays(tmp_path):
    path = tmp_path / "diverged.nc"
    proc = flexarm("run", "paper-08", "--set", "sim.divergence_angle=0.2", "-o", path, "-q")
    assert_one_line_error(proc, 1, "flexarm: simulation failed: paper-08: diverged")
    assert path.is_file()  # the partial run is data: written whole, status in its attributes
    replay = flexarm("replay", path)
    assert replay.returncode == 0, replay.stderr


def test_run_another_controller_with_figures(tmp_path):
    """``flexarm run --set controller.kind=explicit-force -o DIR``: no λ̂ estimator and no
    adaptive gains — the verdict leaves λ̂ out, Fig. 9 (APIDSMC's gains) is not drawn, and
    Fig. 7's σ panel says it is not logged (it raised KeyError / AttributeError before)."""
    r = flexarm("run", "paper-08", "--set", "controller.kind=explicit-force", "--set",
                "sim.duration=5", "--json", "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["observer"] is None
    assert summary["verdict"]["lambda_off_bounds"] is None  # not applicable (as in compare)
    assert not any("λ̂" in f for f in summary["verdict"]["failures"])
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == ["fig7.png", "fig8.png", "metrics.json", "scenario.toml"]


@pytest.mark.parametrize("sets", [
    ["plant.environment.surface_angle_deg=0"],  # the arm at rest on the surface
    ["initial.tip_angle=1.0", "initial.motor_angle=1.0"],  # inside it (θe = 25°)
])
def test_a_scenario_that_starts_in_contact_is_refused(sets):
    """A run used to start inside the surface and report 'never touched the surface' with
    F_e = 20 N; a scenario starts in free motion (θc(0) < θe), said in one line."""
    proc = flexarm("run", "paper-08", *(a for kv in sets for a in ("--set", kv)))
    assert_one_line_error(proc, 2, "θc(0)", "plant.environment.surface_angle",
                          "valid range θc(0) < θe")
