"""Monte Carlo: one SeedSequence child per sample, recorded, replayable alone."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from flexarm.errors import ParameterError
from flexarm.studies.montecarlo import (
    mc_plan,
    parse_distribution,
    replay_sample,
    sample_rng,
    sample_variant,
)
from flexarm.studies.runner import run_plan

DISTS = ["plant.link.tip_mass=rel(30%)", "plant.motor.viscous_friction=normal(0.0596, 0.004)",
         "plant.environment.stiffness=uniform(5000, 6500)"]
SEED = 20261213


@pytest.fixture(scope="module")
def mc(short_base):
    plan = mc_plan(short_base, DISTS, samples=8, seed=SEED, chunk_size=3)
    return plan, run_plan(plan)


def test_sample_replayed_alone_gives_identical_metrics(short_base, mc):
    _, result = mc
    table = result.table
    k = 5
    row = table[table["sample"] == k].iloc[0]
    assert row["seed"] == SEED
    replayed = replay_sample(short_base, DISTS, int(row["seed"]), int(row["sample"]))
    for col in table.columns:
        if col in ("run",):
            continue
        a, b = row[col], replayed[col]
        if isinstance(a, float) and np.isnan(a):
            assert np.isnan(b), col
        else:
            assert a == b, (col, a, b)  # exactly: same seed, same kernel


def test_sample_depends_only_on_seed_and_index(short_base):
    d = [parse_distribution(x) for x in DISTS]
    small = mc_plan(short_base, d, samples=3, seed=SEED).variants
    large = mc_plan(short_base, d, samples=7, seed=SEED).variants
    assert tuple(small) == large[:3] == small[:3]
    # sample k is the k-th child of SeedSequence(seed).spawn(...)
    child = np.random.SeedSequence(SEED).spawn(3)[2]
    assert np.random.default_rng(child).random() == sample_rng(SEED, 2).random()
    assert sample_variant(short_base, d, SEED, 2) == large[2]
    other = mc_plan(short_base, d, samples=3, seed=SEED + 1).variants
    assert other[0].params != small[0].params


def test_relative_distribution_stays_within_band(short_base):
    base_m = short_base.plant.link.tip_mass
    plan = mc_plan(short_base, ["plant.link.tip_mass=rel(10%)"], samples=200, seed=1)
    m = np.array([v.params["plant.link.tip_mass"] for v in plan.variants])
    assert np.all(np.abs(m / base_m - 1.0) <= 0.10)
    assert m.min() < base_m * 0.95 and m.max() > base_m * 1.05


def test_out_of_range_sample_is_a_recorded_outcome(short_base):
    # a normal wide enough to draw negative masses: those rows are "invalid", the study runs
    plan = mc_plan(short_base, ["plant.link.tip_mass=normal(0.5, 2.0)"], samples=6, seed=3,
                   chunk_size=6)
    table = run_plan(plan).table
    invalid = table[table["status"] == "invalid"]
    assert 0 < len(invalid) < len(table)
    assert invalid["message"].str.contains("tip_mass").all()
    assert invalid["e_p_deg"].isna().all()
    assert (table.loc[table["status"] != "invalid", "plant.link.tip_mass"] > 0).all()


@pytest.mark.parametrize("text, match", [
    ("plant.link.tip_mass=gauss(1,2)", "expected key.path=uniform"),
    ("plant.link.tip_mass=uniform(2,1)", "a < b"),
    ("plant.link.tip_mass=normal(1,-1)", "std ≥ 0"),
    ("plant.link.tip_mass=rel(1,2)", "one percentage"),
])
def test_bad_distributions_are_named(text, match):
    with pytest.raises(ParameterError, match=match):
        parse_distribution(text)


def test_bad_study_inputs_are_named(short_base):
    with pytest.raises(ParameterError, match="unknown key 'tip_mas'"):
        mc_plan(short_base, ["plant.link.tip_mas=rel(5%)"], samples=2)
    with pytest.raises(ParameterError, match="samples = 0"):
        mc_plan(short_base, ["plant.link.tip_mass=rel(5%)"], samples=0)
    with pytest.raises(ParameterError, match="seed = -1"):
        mc_plan(short_base, ["plant.link.tip_mass=rel(5%)"], samples=2, seed=-1)
    with pytest.raises(ParameterError, match="not a number"):
        mc_plan(short_base, ["controller.feedforward=rel(5%)"], samples=2)


def test_summary_counts_outcomes(mc):
    _, result = mc
    s = result.summary()
    assert s["n_runs"] == 8
    assert sum(s["fractions"][k] for k in ("completed", "diverged", "failed", "invalid")) \
        == pytest.approx(1.0)
    st = s["metrics"]["e_p_deg"]
    e_p = result.table.loc[result.table["status"] == "completed", "e_p_deg"]
    assert st["max"] == e_p.max() and st["mean"] == pytest.approx(e_p.mean())
    worst = s["worst"]["runs"][0]
    assert worst["rmse"] == result.table["rmse"].max()
    assert isinstance(result.table, pd.DataFrame)


def test_replay_of_a_sample_outside_the_plan_is_refused():
    """``flexarm mc … -n 10 --replay 500``: exit 2 naming the valid range (it printed a row
    of a sample the study does not have)."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "flexarm", "mc", "paper-08", "--dist",
                        "plant.link.tip_mass=rel(30%)", "-n", "10", "--replay", "500"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stdout == ""
    assert "0 ≤ replay ≤ 9" in r.stderr and len(r.stderr.strip().splitlines()) == 1
