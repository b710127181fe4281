"""flexarm compare: the library (metrics equal `flexarm run`'s, battery, Monte Carlo) and the
CLI (a controller from an entry point, bad input → exit 2 with nothing written)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.evaluation.compare import TABLE_COLUMNS, build_controller, compare, mc_plants
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario, scenario_metrics

SHORT = ["sim.duration=5.0"]  # past t_p = 4.5 s: every metric is defined
RUN_KEYS = ("scenario", "e_p_deg", "e_f_N", "rmse", "rmsv_V", "u_max_V", "time_saturated_s",
            "t_contact_s", "force_final_N", "force_error_final_pct", "status", "message",
            "contact_ratio", "desired_force_N", "verdict", "flexarm_version")


@pytest.fixture(scope="module")
def short():
    return apply_overrides(load_scenario("paper-08"), SHORT)


@pytest.fixture(scope="module")
def two(short):
    return compare(short, ["apidsmc", "rigid-impedance"], robustness=True)


def test_apidsmc_is_the_scenarios_controller(short):
    assert build_controller("apidsmc", short) == short.controller


def test_json_holds_the_run_keys_and_equals_flexarm_run(two, short):
    j = two.to_json()
    assert list(j) == ["apidsmc", "rigid-impedance"]
    for d in j.values():
        assert set(RUN_KEYS) <= set(d)
        assert set(d["nominal_runs"]) == {"0.8", "0.7"}
    ref = scenario_metrics(short, run_scenario(short)).to_dict()
    assert {k: j["apidsmc"][k] for k in ref} == ref
    # paper-08 is the λ = 0.8 run
    assert j["apidsmc"]["nominal_runs"]["0.8"] == ref
    assert j["apidsmc"]["nominal_runs"]["0.7"]["e_f_N"] != ref["e_f_N"]
    # λ̂ is not judged for a controller that does not estimate it
    assert j["rigid-impedance"]["verdict"]["lambda_off_bounds"] is None
    json.dumps(j)


def test_table_and_battery(two):
    df = two.table()
    assert set(TABLE_COLUMNS) <= set(df.columns)
    assert len(df) == 2 * 3
    rob = two.runs["rigid-impedance"].robustness
    assert rob["n_runs"] == 27 + 5 + 9 + 9  # §6.2 (with its 3 F_d), §6.3, §6.4, §6.5
    assert 0.0 <= rob["fraction_diverged"] <= 1.0
    assert rob["worst_deviation_deg"] > 0.0
    nominal = [r for r in rob["runs"] if not r["perturbed"]]
    assert len(nominal) == 3 + 1 + 1 + 1 and all(r["deviation_deg"] == 0.0 for r in nominal)
    # the rigid design ignores λ and the flexibility: it settles far from F_d
    assert two.runs["rigid-impedance"].summary["force_final_N"] < 15.0


def test_battery_keeps_the_design_model(short):
    from flexarm.evaluation.compare import _battery, _with

    study, label, overrides, group, is_nominal = next(
        b for b in _battery(short) if b[0] == "payload" and not b[4])
    s = _with(short, overrides)
    assert s.plant.link.tip_mass != short.plant.link.tip_mass
    assert build_controller("rigid-impedance", s).nominal == short.nominal


def test_mc_plants_are_seeded(short):
    a, b = mc_plants(short, 3, seed=1), mc_plants(short, 3, seed=1)
    assert a == b and a != mc_plants(short, 3, seed=2)
    masses = [p.link.tip_mass / short.plant.link.tip_mass for p in a]
    assert all(0.5 <= m <= 1.5 for m in masses) and len(set(masses)) == 3


def test_monte_carlo(short):
    c = compare(short, ["explicit-force"], mc=3)
    mc = c.runs["explicit-force"].mc
    assert mc["n"] == 3 and mc["fraction_diverged"] == 0.0
    assert np.all(np.isfinite(mc["metrics"]["e_f_N"]))
    assert c.to_json()["explicit-force"]["monte_carlo"]["n"] == 3


def test_bad_input(short):
    with pytest.raises(ParameterError, match=r"no-such.*valid controllers"):
        compare(short, ["no-such"])
    with pytest.raises(ParameterError, match="mc = -1"):
        compare(short, ["apidsmc"], mc=-1)
    with pytest.raises(ParameterError, match="parameters given for"):
        compare(short, ["apidsmc"], params={"pd": {}})


# ------------------------------------------------------------------ CLI, entry point
PACKAGE = '''
from typing import ClassVar

import numpy as np
from numba import njit

from flexarm.control.base import CompiledController
from flexarm.control.trajectory import PaperTrajectory


@njit(cache=False)
def motor_pd_step(k, t, y, cp, cs, out):
    thd = cp[2] * min(t, 3.0) / 3.0
    return cp[0] * (thd - y[0]) - cp[1] * y[1] + cp[3]


@njit(cache=False)
def nan_step(k, t, y, cp, cs, out):
    return np.nan


class MotorPD(CompiledController):
    step_function: ClassVar = motor_pd_step

    def __init__(self, desired_force=20.0, trajectory=None, kp=400.0, kd=40.0):
        self.desired_force, self.kp, self.kd = desired_force, kp, kd
        self.trajectory = trajectory or PaperTrajectory()

    def parameter_vector(self, plant, settings):
        return np.array([self.kp, self.kd, 0.5, 0.0])


class Broken(MotorPD):
    step_function: ClassVar = nan_step
'''


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """A tiny package 'benchctl' 'installed' by its dist-info on a PYTHONPATH entry."""
    root = tmp_path_factory.mktemp("site")
    (root / "benchctl").mkdir()
    (root / "benchctl" / "__init__.py").write_text(textwrap.dedent(PACKAGE))
    info = root / "benchctl-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: benchctl\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[flexarm.controllers]\nbench-pd = benchctl:MotorPD\nbench-nan = benchctl:Broken\n")
    return root


def flexarm(*args, site):
    exe = Path(sys.executable).with_name("flexarm")
    env = {**os.environ, "PYTHONPATH": str(site), "COLUMNS": "200"}
    return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, env=env,
                          timeout=600)


def test_cli_entry_point_controller(site, tmp_path):
    out = tmp_path / "out"
    proc = flexarm("compare", "paper-08", "-c", "bench-pd", "--set", SHORT[0], "--json",
                   "-q", "-o", out, site=site)
    assert proc.returncode == 0, proc.stderr
    j = json.loads(proc.stdout)
    assert list(j) == ["bench-pd"] and j["bench-pd"]["status"] == "completed"
    assert {p.name for p in out.iterdir()} >= {"compare.json", "compare.csv", "responses.png"}


@pytest.mark.parametrize("name, needle", [("no-such", "valid controllers"),
                                          ("bench-nan", "returned u = nan")])
def test_cli_bad_controller_exit_2_nothing_written(site, tmp_path, name, needle):
    out = tmp_path / "out"
    proc = flexarm("compare", "paper-08", "-c", name, "-o", out, site=site)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    err = proc.stderr.strip()
    assert err.startswith("flexarm: error:") and "\n" not in err and needle in err
    assert not out.exists()


def test_a_run_that_did_not_complete_shows_its_status_not_numbers():
    """A controller that diverges mid-run: the table (and compare.csv) says "diverged" and
    leaves its metrics empty — not e_f = 0 N over a window it never reached."""
    from flexarm.evaluation.compare import Comparison, ControllerRuns

    done = {"status": "completed", "e_p_deg": 0.1, "e_f_N": 0.3, "rmsv_V": 1.9, "u_max_V": 6.0,
            "time_saturated_s": 0.0, "force_error_final_pct": 0.8}
    broke = {**done, "status": "diverged", "e_f_N": 0.0}
    c = Comparison(scenario=None, runs={
        "good": ControllerRuns("good", None, done, None, {0.8: done}),
        "bad": ControllerRuns("bad", None, broke, None, {0.8: broke})})
    df = c.table()
    assert list(df["status"]) == ["completed", "completed", "diverged", "diverged"]
    bad = df[df["controller"] == "bad"]
    assert bad[list(TABLE_COLUMNS[:6])].isna().all().all()
    assert df.loc[df["controller"] == "good", "e_f_N"].tolist() == [0.3, 0.3]
    assert "status" in df.to_csv(index=False).splitlines()[0]


def test_a_python_controller_object_is_compared_beside_a_registered_one():
    """A policy (any object with step(k, t, y) -> u, e.g. flexarm.envs.policy's) runs
    through the same evaluation by the Python loop; its numbers are simulate's."""
    import flexarm
    from flexarm.control.pd import PDController
    from flexarm.control.trajectory import PaperTrajectory
    from flexarm.plant.layout import Y_DTHM, Y_THM
    from flexarm.sim.engine import simulate

    from flexarm.io.scenario import scenario_of

    s = scenario_of("paper-08", {"sim.duration": 5.0})
    compiled_pd = PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory(),
                               desired_force=20.0)

    class PythonPD:  # the same law in Python: what a learned policy looks like to compare
        label = "python-pd"
        desired_force = 20.0
        trajectory = PaperTrajectory()

        def step(self, k, t, y):
            from flexarm.control.trajectory import trajectory

            thd, dthd, _ = trajectory(self.trajectory.vector(), t)
            return 200.0 * (thd - y[Y_THM]) + 20.0 * (dthd - y[Y_DTHM])

    out = flexarm.compare(s, ["apidsmc", PythonPD()], progress=False)
    assert list(out.runs) == ["apidsmc", "python-pd"]
    t = out.table()
    row = t[(t.controller == "python-pd") & (t.run == "as given")].iloc[0]
    ref = simulate(s.plant, compiled_pd, s.sim, initial=s.initial)
    from flexarm.analysis.metrics import paper_metrics

    m = paper_metrics(ref, t_c=s.metrics.t_c, t_p=s.metrics.t_p, t_f=s.sim.duration)
    assert row["e_p_deg"] == pytest.approx(m.e_p_deg, rel=1e-9)
    assert row["status"] == "completed"
    with pytest.raises(ParameterError, match=r"python-pd.*Python controller"):
        flexarm.compare(s, ["apidsmc", PythonPD()], mc=4, progress=False)
