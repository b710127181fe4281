"""The tuning study end to end: resume, a known optimum, outputs, the CLI's errors."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("optuna")
pytest.importorskip("cmaes")

from typer.testing import CliRunner

from flexarm.cli import app
from flexarm.io.scenario import apply_overrides, load_scenario
from flexarm.sim.batch import METRIC_NAMES
from flexarm.tuning import study as study_mod
from flexarm.tuning.expr import parse_objective
from flexarm.tuning.outputs import summary, write_outputs
from flexarm.tuning.robust import uncertainty_set
from flexarm.tuning.space import check_space, parse_param
from flexarm.tuning.study import TuneProblem, completed, run_tune

SHORT = "sim.duration=5.0"   # the shortest run with a force window (t_p = 4.5 s)


@pytest.fixture(scope="module")
def base():
    return apply_overrides(load_scenario("paper-08"), [SHORT])


def problem(base, params=("controller.k_s=0.01:10:log",), **kw):
    ps = tuple(parse_param(p) for p in params)
    variants = kw.pop("variants", None) or tuple(uncertainty_set(
        base, dists=["plant.link.tip_mass=rel(20%)"], samples=1, seed=1))
    return TuneProblem(base=base, params=ps,
                       objective=parse_objective(kw.pop("objective", "e_p_deg+0.1*rmsv_V"),
                                                 study_mod.objective_metrics()),
                       variants=variants, baseline=check_space(base, list(ps)), **kw)


def test_resume_keeps_trials_and_runs_only_the_missing(base, tmp_path, monkeypatch):
    calls = []
    real = study_mod.evaluate
    monkeypatch.setattr(study_mod, "evaluate",
                        lambda p, v, **k: calls.append(dict(v)) or real(p, v, **k))
    pr = problem(base)
    first = [(t.number, t.params, t.value, t.datetime_complete)
             for t in completed(run_tune(pr, tmp_path, 3))]
    assert len(calls) == 3 and first[0][1] == {"controller.k_s": 0.1}   # baseline first
    again = completed(run_tune(pr, tmp_path, 5))
    assert len(again) == 5 and len(calls) == 5
    assert [(t.number, t.params, t.value, t.datetime_complete) for t in again[:3]] == first
    assert [t.user_attrs.get("baseline", False) for t in again].count(True) == 1
    run_tune(pr, tmp_path, 4)                     # fewer than there are: nothing runs
    assert len(calls) == 5
    written = write_outputs(pr, again, tmp_path)
    assert {p.name for p in written} == {"best.toml", "trials.parquet", "tune.json",
                                         "convergence.png", "pareto.png"}
    s = summary(pr, again)
    assert s["n_trials"] == 5 and set(s["best_params"]) == {"controller.k_s"}
    assert s["best_value"] <= s["baseline_value"]
    best = load_scenario(tmp_path / "best.toml")
    assert best.controller.k_s == pytest.approx(s["best_params"]["controller.k_s"])
    import pandas as pd

    df = pd.read_parquet(tmp_path / "trials.parquet")
    assert list(df["trial"]) == [0, 1, 2, 3, 4] and "nominal.e_p_deg" in df


def test_a_killed_trial_is_failed_and_the_baseline_run_again(base, tmp_path):
    from optuna.trial import TrialState

    pr = problem(base)
    st = study_mod.open_study(pr, tmp_path)
    t = st.ask()                                  # the enqueued baseline, left running …
    t.set_user_attr("pid", 2**22 + 12345)         # … by a process that is gone
    import socket

    t.set_user_attr("host", socket.gethostname())
    st = completed(run_tune(pr, tmp_path, 2))
    assert len(st) == 2 and st[0].params == {"controller.k_s": 0.1}
    assert st[0].user_attrs["baseline"]
    states = [x.state for x in study_mod.open_study(pr, tmp_path).get_trials()]
    assert states.count(TrialState.FAIL) == 1


def test_constraints_make_trials_infeasible(base, tmp_path):
    pr = problem(base, max_saturation=0.0, max_force_error=0.0)
    out = study_mod.evaluate(pr, {"controller.k_s": 0.1})
    assert not out["feasible"] and out["value"] >= study_mod.PENALTY
    assert any("force error" in v for v in out["violations"])
    ok = study_mod.evaluate(problem(base), {"controller.k_s": 0.1})
    assert ok["feasible"] and ok["value"] < study_mod.PENALTY
    assert ok["robust_value"] == ok["value"] and ok["nominal_value"] > 0


def test_cma_es_finds_a_known_optimum(base, tmp_path, monkeypatch):
    """A quadratic bowl through the same study (sampler, storage, space): the optimum
    (k_s, η2) = (0.3, 2.0) is found within 5 % in 80 trials."""
    def bowl(p, v, **k):
        val = (v["controller.k_s"] / 0.3 - 1) ** 2 + (v["controller.eta2"] / 2.0 - 1) ** 2
        return {"value": val, "feasible": True, "nominal_value": val, "robust_value": val,
                "violations": [], "metrics": {}}

    monkeypatch.setattr(study_mod, "evaluate", bowl)
    pr = problem(base, ("controller.k_s=0.01:10:log", "controller.eta2=0.1:20"))
    best = min(completed(run_tune(pr, tmp_path, 80)), key=lambda t: t.value)
    assert best.params["controller.k_s"] == pytest.approx(0.3, rel=0.05)
    assert best.params["controller.eta2"] == pytest.approx(2.0, rel=0.05)


def test_cli_json_and_validate(tmp_path):
    runner = CliRunner()
    args = ["tune", "paper-08", "--set", SHORT, "-p", "controller.k_s=0.01:10:log",
            "-p", "controller.observer=true,false", "--corners", "payload", "--robust", "cvar90",
            "-n", "2", "-o", str(tmp_path), "--json", "-q"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert set(out) >= {"best_value", "best_params", "n_trials", "baseline_value"}
    assert out["n_trials"] == 2 and out["n_runs_per_trial"] == 5
    assert set(out["best_params"]) == {"controller.k_s", "controller.observer"}
    v = runner.invoke(app, ["validate", str(tmp_path / "best.toml")])
    assert v.exit_code == 0, v.output
    other = runner.invoke(app, [*args[:-4], "-n", "2", "-o", str(tmp_path), "--seed", "1"])
    assert other.exit_code == 2 and "another tuning study" in other.stderr


@pytest.mark.parametrize(("extra", "what"), [
    (["-p", "controller.nope=1:2"], "unknown key"),
    (["-p", "controller.k_s=2:1"], "LOW = 2.0 ≥ HIGH = 1.0"),
    (["-p", "controller.k_s=1:2", "--objective", "bogus*2"], "unknown metric 'bogus'"),
    (["-p", "controller.k_s=1:2", "--objective", "__import__('os')"], "not allowed"),
    (["-p", "controller.k_s=1:2", "--robust", "median"], "worst, cvar90, mean"),
    (["-p", "controller.k_s=1:2", "--corners", "nope"], "--corners 'nope'"),
    (["--recipe", "nope"], "valid recipes are paper-claims"),
    (["-p", "controller.k_s=1:2", "--no-worse", "e_p_deg,t_contact_s"],
     "--no-worse 't_contact_s'"),
    (["-p", "controller.k_s=1:2", "--corners", "payload:-1"], "not a number > 0"),
    ([], "no search space"),
])
def test_cli_bad_input_is_one_line_exit_2(tmp_path, extra, what):
    r = CliRunner().invoke(app, ["tune", "paper-08", "-o", str(tmp_path), *extra])
    assert r.exit_code == 2, r.output
    assert what in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "tune.db").exists()


def test_infeasible_trials_keep_a_slope(base, monkeypatch):
    """Losing the contact at fewer runs scores better: the penalty sums the excess over the
    runs (with the largest alone, every lost contact scored the same and CMA-ES was blind)."""
    import numpy as np
    import pandas as pd

    from flexarm.studies import runner
    from flexarm.tuning.study import PENALTY, evaluate

    def fake(errors):
        def run_chunk(s, variants, start, **kw):
            n = len(errors)
            df = pd.DataFrame({k: np.zeros(n) for k in METRIC_NAMES})
            df["status"] = ["completed"] * n
            df["label"] = [f"run {i}" for i in range(n)]
            df["force_error_final_pct"] = errors
            return df, None
        return run_chunk

    p = problem(base, max_force_error=5.0, variants=tuple(
        runner.Variant(overrides=()) for _ in range(3)))
    scores = []
    for errors in ([0.0, -100.0, 0.0], [0.0, -100.0, -100.0], [2.0, -100.0, -100.0]):
        monkeypatch.setattr(study_mod, "run_chunk", fake(errors))  # where evaluate looks it up
        r = evaluate(p, {"controller.k_s": 0.1})
        assert not r["feasible"] and r["value"] > PENALTY
        scores.append(r["value"])
    assert scores[0] < scores[1] == scores[2]


def test_no_worse_than_baseline_runs_it_in_the_same_batch(base, monkeypatch):
    """--no-worse: the scenario's own gains run as the last run of every trial's batch; its
    nominal metrics are the limits (trial 0 meets them with equality, bit for bit)."""
    seen = []
    real = study_mod.run_chunk
    monkeypatch.setattr(study_mod, "run_chunk",
                        lambda s, v, *a, **k: seen.append(len(v)) or real(s, v, *a, **k))
    keys = ("e_p_deg", "rmsv_V")
    pr = problem(base, no_worse=keys)
    own = study_mod.evaluate(pr, {"controller.k_s": 0.1})
    assert seen == [len(pr.variants) + 1]                     # one batch, one extra run
    assert own["feasible"], own["violations"]
    assert own["baseline_limits"] == {k: own["metrics"][k] for k in keys}
    outs = [study_mod.evaluate(pr, {"controller.k_s": ks}) for ks in (0.02, 3.0)]
    for o in outs:
        assert o["baseline_limits"] == own["baseline_limits"]
        worse = [k for k in keys if o["metrics"][k] > own["metrics"][k]]
        assert o["feasible"] == (not worse)
        assert all(any(f"nominal {k}" in v for v in o["violations"]) for k in worse)
    assert not all(o["feasible"] for o in outs)               # the constraint bites
    free = study_mod.evaluate(problem(base), {"controller.k_s": 3.0})
    assert free["baseline_limits"] == {}


def test_objective_reads_the_nominal_run_and_corner_scales(base):
    """nominal_<metric> is the nominal run's value in every run; a corner study's scale
    divides its runs' values (a shared corner takes the smaller scale)."""
    import numpy as np

    from flexarm.tuning.robust import SCALE, corner_variants

    corners = corner_variants(base, "payload:0.7,payload-motor:0.6")
    by_label = {v.label: v.params.get(SCALE) for v in corners}
    assert by_label["§6.3 tip_mass -50%"] == 0.7
    assert by_label["§6.3 tip_mass -25%"] == 0.7
    assert by_label["§6.5 tip_mass -25%"] == 0.6          # §6.5's own run of that corner
    assert by_label["§6.5 tip_mass -25%, viscous_friction +10%"] == 0.6
    twice = corner_variants(base, "payload:0.7,payload:0.5")   # the same runs: the smaller
    assert [v.params[SCALE] for v in twice] == [0.5] * 4
    variants = (uncertainty_set(base)[0], *corners[:3])
    names = study_mod.objective_metrics()
    pr = problem(base, variants=variants, objective="nominal_e_p_deg")
    o = study_mod.evaluate(pr, {"controller.k_s": 0.1})
    scales = np.array([v.params[SCALE] for v in variants[1:]])
    assert o["robust_value"] == pytest.approx(o["metrics"]["e_p_deg"] / scales.min())
    pr2 = TuneProblem(base=base, params=pr.params, variants=variants, baseline=pr.baseline,
                      objective=parse_objective("e_p_deg - nominal_e_p_deg", names))
    assert study_mod.evaluate(pr2, {"controller.k_s": 0.1})["nominal_value"] == 0.0
    with pytest.raises(Exception, match="scale 'x'"):
        corner_variants(base, "payload:x")


def test_two_workers_share_one_study(base, tmp_path):
    """--workers 2: two processes on the one SQLite storage end with exactly n completed
    trials, numbered 0…n−1 once each, the baseline once, both workers at work, no point
    proposed twice; a rerun with more trials continues the same study."""
    pr = problem(base, variants=tuple(uncertainty_set(base, corners="payload")))
    st = run_tune(pr, tmp_path, 8, workers=2)
    done = completed(st)
    assert len(done) == 8 == len(st.get_trials())
    assert sorted(t.number for t in done) == list(range(8))
    assert [bool(t.user_attrs.get("baseline")) for t in done].count(True) == 1
    assert {t.user_attrs["worker"] for t in done} == {0, 1}
    assert len({t.user_attrs["pid"] for t in done}) == 2
    assert len({tuple(sorted(t.params.items())) for t in done}) == 8
    more = completed(run_tune(pr, tmp_path, 11, workers=2))
    assert sorted(t.number for t in more) == list(range(11))
    assert {t.number: t.value for t in more if t.number < 8} == {t.number: t.value
                                                                  for t in done}


def test_cli_text_names_what_the_best_still_violates(tmp_path):
    r = CliRunner().invoke(app, ["tune", "paper-08", "--set", SHORT, "-p",
                                 "controller.k_s=0.01:10:log", "--max-force-error", "0",
                                 "-n", "2", "-o", str(tmp_path), "-q"])
    assert r.exit_code == 0, r.output
    text = " ".join(r.stdout.split())
    assert "(infeasible)" in text and "still violated: final force error" in text
