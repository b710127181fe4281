"""`flexarm excite` and `flexarm identify` as a user runs them (a subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from .conftest import TRUTH, truth_scenario, value

SIX = [a for k in TRUTH for a in ("-p", k)]


def _flexarm(*args, cwd):
    return subprocess.run([sys.executable, "-m", "flexarm", *args], capture_output=True,
                          text=True, timeout=600, cwd=cwd)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """truth.toml (the paper's arm with other numbers and real sensors) and the log of its
    default excitation, written by `flexarm excite --log`."""
    from flexarm.io.scenario import scenario_to_toml

    d = tmp_path_factory.mktemp("rig")
    s = truth_scenario(**{"sensors.encoder_resolution": 3.8e-4,
                          "sensors.torque_noise_std": 0.05})
    (d / "truth.toml").write_text(scenario_to_toml(s))
    out = _flexarm("excite", "truth.toml", "-o", "input.csv", "--log", "log.csv", cwd=d)
    assert out.returncode == 0, out.stderr
    assert "in contact" in out.stdout and (d / "input.csv").is_file()
    return d


def test_identify_prints_the_json_and_writes_a_scenario_that_runs(rig):
    out = _flexarm("identify", "log.csv", "-S", "paper-08", *SIX, "--signals",
                   "motor_angle,coupling_torque", "--json", "-o", "fit", cwd=rig)
    assert out.returncode == 0, out.stderr
    rec = json.loads(out.stdout)
    assert set(rec) >= {"estimates", "stderr", "ci95", "fit_percent", "cost",
                        "n_evaluations", "converged"}
    assert rec["converged"] and set(rec["estimates"]) == set(TRUTH)
    truth = truth_scenario()
    for k in TRUTH:  # noisy sensors: near the truth, and inside its interval
        assert rec["estimates"][k] == pytest.approx(value(truth, k), rel=0.01), k
    assert rec["n_evaluations"] < 400 and rec["fit_percent"]["motor_angle"] > 99
    for name in ("identified.toml", "identify.json", "fit.csv", "residuals.png"):
        assert (rig / "fit" / name).is_file()
    assert _flexarm("validate", "fit/identified.toml", cwd=rig).returncode == 0
    run = _flexarm("run", "fit/identified.toml", "--set", "sim.duration=5.0", "--json",
                   cwd=rig)
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize("content, needle", [
    ("time [s],voltage [V],motor_angle [rad]\n" + "".join(f"{k / 1000},0,{k}\n"
                                                         for k in range(50)), "at least 100"),
    ("time,motor_angle\n" + "".join(f"{k / 1000},0\n" for k in range(200)), "no voltage"),
    ("hello, world\nthis is text\n", "no time column"),
])
def test_a_bad_log_is_exit_2_and_nothing_written(rig, content, needle):
    (rig / "bad.csv").write_text(content)
    out = _flexarm("identify", "bad.csv", "-S", "paper-08", "-p", "plant.link.tip_mass",
                   "-o", "nothing", cwd=rig)
    assert out.returncode == 2, out.stderr
    assert out.stderr.count("\n") == 1 and needle in out.stderr and "bad.csv" in out.stderr
    assert not (rig / "nothing").exists()


def test_an_unidentifiable_parameter_is_exit_2_and_nothing_written(rig):
    out = _flexarm("excite", "truth.toml", "--offset", "0", "--duration", "3", "-o", "i.csv",
                   "--log", "free.csv", cwd=rig)
    assert out.returncode == 0 and "in contact 0.0 %" in out.stdout, out.stdout
    out = _flexarm("identify", "free.csv", "-S", "paper-08", "-p", "plant.link.tip_mass",
                   "-p", "plant.environment.stiffness", "-o", "nothing", cwd=rig)
    assert out.returncode == 2
    assert "plant.environment.stiffness: the log does not determine it" in out.stderr
    assert not (rig / "nothing").exists()


def test_an_excitation_that_leaves_the_range_is_refused(rig):
    out = _flexarm("excite", "truth.toml", "--offset", "4", "--amplitude", "1",
                   "--angle-range", "-10:30", "-o", "x.csv", cwd=rig)
    assert out.returncode == 2  # the motor bends the link past the surface to 30°
    assert "motor angle to 30." in out.stderr and "outside --angle-range -10:30°" in out.stderr
    assert not (rig / "x.csv").exists()
    out = _flexarm("excite", "truth.toml", "--offset", "8", "--amplitude", "3", "-o", "x.csv",
                   cwd=rig)
    assert out.returncode == 2 and "valid range ≤ u_sat = 10 V" in out.stderr
