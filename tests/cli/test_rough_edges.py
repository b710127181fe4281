"""Rough edges by kind, as a user meets them (the CLI in a subprocess): bad input is one
line naming the file or the parameter, exit 2, and leaves no directory behind."""

from __future__ import annotations

import errno
import subprocess
import sys

import pytest

from flexarm._atomic import atomic_write


def _flexarm(*args, cwd):
    return subprocess.run([sys.executable, "-m", "flexarm", *args], capture_output=True,
                          text=True, timeout=600, cwd=cwd)


def _one_line_error(out, *needles):
    assert out.returncode == 2, (out.returncode, out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("flexarm: error: "), out.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])


@pytest.mark.parametrize("objective, why", [
    ("e_p_deg/0", "never finite"),
    ("9**9**9**9", "reads no metric"),
    ("1", "reads no metric"),
    ("0*rmsv_V", "cannot rank trials"),
])
def test_an_objective_that_cannot_rank_trials_is_refused(tmp_path, objective, why):
    out = _flexarm("tune", "paper-08", "-n", "2", "-p", "controller.k_s=0.01:10:log",
                   "--objective", objective, "-o", "T",
                   cwd=tmp_path)
    _one_line_error(out, objective, why)
    assert not (tmp_path / "T").exists()


def test_a_damaged_tuning_database_is_named(tmp_path):
    (tmp_path / "T").mkdir()
    (tmp_path / "T" / "tune.db").write_bytes(b"this is not SQLite" * 100)
    out = _flexarm("tune", "paper-08", "-n", "1", "--set", "sim.duration=5.0", "-p",
                   "controller.k_s=0.01:10:log", "-o", "T",
                   cwd=tmp_path)
    _one_line_error(out, "tune.db", "not a readable tuning database")


def test_a_damaged_study_table_is_named(tmp_path):
    made = _flexarm("mc", "paper-08", "--dist", "plant.link.tip_mass=rel(5%)", "-n", "2",
                    "--set", "sim.duration=5.0", "-o", "study", "-q", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    (tmp_path / "study" / "runs.parquet").write_bytes(b"PAR1x")  # 5 bytes: truncated
    out = _flexarm("plot", "study", "-o", "figs", cwd=tmp_path)
    _one_line_error(out, "runs.parquet", "not a readable Parquet table")


def test_a_directory_is_not_a_scenario(tmp_path):
    (tmp_path / "d.toml").mkdir()
    _one_line_error(_flexarm("run", "d.toml", cwd=tmp_path), "d.toml", "is a directory")


def test_compare_monte_carlo_is_capped(tmp_path):
    out = _flexarm("compare", "paper-08", "-c", "apidsmc", "--mc", "20000000", "-o", "C",
                   cwd=tmp_path)
    _one_line_error(out, "mc = 20000000", "valid range 0 ≤ mc ≤ 100000")
    assert not (tmp_path / "C").exists()


def test_a_failed_write_names_its_file(tmp_path):
    def full(tmp):
        tmp.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    target = tmp_path / "run.nc"
    with pytest.raises(OSError) as exc:
        atomic_write(target, full)
    assert exc.value.errno == errno.ENOSPC and str(target) in str(exc.value)
    assert not list(tmp_path.iterdir())  # nothing half-written


def test_tune_with_dist_has_default_robust_samples():
    from flexarm.io.scenario import load_scenario
    from flexarm.tuning.robust import DEFAULT_ROBUST_SAMPLES, uncertainty_set

    s = load_scenario("paper-08")
    runs = uncertainty_set(s, dists=["plant.link.tip_mass=rel(50%)"])
    assert len(runs) == 1 + DEFAULT_ROBUST_SAMPLES
    assert len(uncertainty_set(s, dists=["plant.link.tip_mass=rel(50%)"], samples=3)) == 4
    with pytest.raises(Exception, match="valid range ≥ 1 with --dist"):
        uncertainty_set(s, dists=["plant.link.tip_mass=rel(50%)"], samples=0)


def test_a_typo_under_plant_is_reported_once_at_its_line(tmp_path):
    (tmp_path / "typo.toml").write_text("[plant.link]\ntipmass = 2.0\n")
    out = _flexarm("run", "typo.toml", cwd=tmp_path)
    _one_line_error(out, "line 2: plant.link.tipmass: unknown key")
    assert "nominal." not in out.stderr  # not echoed from the controller's model
    (tmp_path / "both.toml").write_text("[plant.link]\ntipmass = 2.0\n"
                                        "[nominal.link]\ntipmass = 3.0\n")
    out = _flexarm("run", "both.toml", cwd=tmp_path)  # two mistakes: two messages
    _one_line_error(out, "line 4: nominal.link.tipmass", "line 2: plant.link.tipmass")


def test_an_empty_output_path_is_refused(tmp_path):
    out = _flexarm("run", "paper-08", "--set", "sim.duration=5.0", "-q", "-o", "", cwd=tmp_path)
    _one_line_error(out, "output '': an empty path")
    assert not list(tmp_path.iterdir())  # nothing written into the working directory


@pytest.mark.parametrize("key, value, names", [
    # a 1e-9 kg tip diverged at 4 ms; a 1e6 N m/rad link at first contact (Block III's
    # fictitious arm past RK4's stability bound even at its 64 sub-steps)
    ("plant.link.tip_mass", "1e-9", ("nominal.link.tip_mass = 1e-09 kg", "tip_mass ≳")),
    ("plant.link.stiffness", "1e6", ("nominal.link.stiffness = 1000000.0", "stiffness ≲")),
    ("plant.environment.stiffness", "1e8", ("nominal.environment.stiffness", "stiffness ≲")),
])
def test_a_model_too_stiff_for_the_fictitious_arm_is_refused(key, value, names):
    from flexarm.errors import ParameterError
    from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario

    s = apply_overrides(load_scenario("paper-08"), [f"{key}={value}"])
    with pytest.raises(ParameterError) as info:
        run_scenario(s)
    for needle in ("Block III's fictitious arm", "too stiff", *names):
        assert needle in str(info.value), (needle, str(info.value))


def test_the_refusal_is_one_line_and_leaves_no_directory(tmp_path):
    out = _flexarm("run", "paper-08", "--set", "plant.link.tip_mass=1e-9", "-q", "-o", "o",
                   cwd=tmp_path)  # refused after -o was made: the directory goes again
    _one_line_error(out, "Block III's fictitious arm", "tip_mass ≳")
    assert not (tmp_path / "o").exists()


def test_a_controller_that_turns_nan_is_named_not_the_plant():
    from flexarm.params import SimSettings, plant_preset
    from flexarm.sim.engine import simulate

    class Broken:  # a Python controller whose command goes NaN at sample 5
        def step(self, k, t, y):
            return float("nan") if k >= 5 else 0.0

    res = simulate(plant_preset("paper"), Broken(), SimSettings(duration=0.1), method="python")
    assert res.status == "diverged"
    assert "the controller's command voltage was non-finite" in res.message
    assert "t = 0.005 s" in res.message


def test_switching_the_controller_keeps_the_task_and_takes_its_defaults():
    from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario

    base = load_scenario("paper-08")
    pd = apply_overrides(base, ["controller.kind=pd", "sim.duration=5.0"])
    # was: controller.kp: required key is missing
    assert (pd.controller.kp, pd.controller.kd, pd.controller.desired_force) == (200.0, 20.0,
                                                                                  20.0)
    res = run_scenario(pd)
    assert res.status == "completed" and res.contact_time is not None  # eq. (56) into it
    ef = apply_overrides(base, ["controller.desired_force=25", "controller.kind=explicit-force"])
    assert ef.controller.desired_force == 25.0  # was: the default 20 N


def test_a_beam_touching_at_its_tip_runs_with_the_lumped_model():
    from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario

    s = apply_overrides(load_scenario("paper-08"), [
        "plant.link_model=beam", "plant.environment.contact_ratio=1", "sim.duration=5.0"])
    assert s.plant.link_model == "beam" and s.controller.nominal.link_model == "lumped"
    assert s.controller.nominal.environment.contact_ratio == 0.95  # never read; valid
    assert s.controller.nominal.link == s.plant.link
    assert run_scenario(s).status == "completed"
    with pytest.raises(Exception, match=r"nominal\.link_model = 'beam'"):
        apply_overrides(s, ["nominal.link_model=beam"])  # said, not mapped


def test_two_tunes_on_one_directory_report_the_same_study(tmp_path):
    import json

    pytest.importorskip("optuna")
    args = [sys.executable, "-m", "flexarm", "tune", "paper-08", "-p", "controller.k0=10:400",
            "-n", "4", "--set", "sim.duration=5.0", "-o", "T", "--json"]
    procs = [subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    first, second = (json.loads(o) for o, _ in outs)
    # was: the first to finish reported before the other's trials were in
    assert first["n_trials"] == second["n_trials"] == 4
    assert (first["best_trial"], first["best_value"]) == (second["best_trial"],
                                                          second["best_value"])


@pytest.mark.parametrize("command", [
    ["study", "payload"],
    ["mc", "paper-08", "--dist", "plant.link.tip_mass=rel(5%)", "-n", "4"],
])
def test_a_studys_workers_are_capped(tmp_path, command):
    # was: accepted, and with --scheduler local that many worker processes
    out = _flexarm(*command, "--workers", "100000", "-o", "o", cwd=tmp_path)
    _one_line_error(out, "workers = 100000: valid range 1 ≤ workers ≤ 256")
    assert not (tmp_path / "o").exists()
