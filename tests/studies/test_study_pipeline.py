"""The study pipeline at the kernel's pace: chunks sized by work, every variant's sub-step
rate from one batched pass, Monte Carlo samples made when their chunk runs — and the same
rows as before, whatever the chunking."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from flexarm.errors import ParameterError
from flexarm.io.perturber import perturb
from flexarm.params import SimSettings, plant_preset
from flexarm.plant import model
from flexarm.sim.engine import choose_substeps, substep_counts
from flexarm.studies import plan as plan_mod
from flexarm.studies.montecarlo import mc_plan, sample_variant, parse_distribution
from flexarm.studies.plan import LazyVariants, StudyPlan, Variant, default_chunk_size
from flexarm.studies.runner import run_plan

DISTS = ["plant.link.tip_mass=relnormal(60%)", "plant.link.stiffness=uniform(10, 4e6)"]


# ------------------------------------------------------------------ chunks sized by work
def test_default_chunk_follows_the_work_of_a_run():
    ten_s = 10_001  # samples of a 10-s run at 1 kHz
    assert default_chunk_size(10, ten_s) == plan_mod.MIN_CHUNK_SIZE      # one chunk of 10
    assert default_chunk_size(10_000, ten_s) == 1250                     # 8 chunks
    assert default_chunk_size(100_000, ten_s) == 1600                    # 16 M samples each
    assert default_chunk_size(100_000, 1_001) == 12_500                  # 1-s runs: 8 chunks
    assert default_chunk_size(10**7, 11) == plan_mod.MAX_CHUNK_SIZE      # capped
    assert default_chunk_size(10**7, 10**8) == plan_mod.MIN_CHUNK_SIZE   # one long run


def test_plans_resolve_their_chunk_size(short_base, tmp_path):
    p = mc_plan(short_base, DISTS[:1], samples=700, seed=1)
    assert p.chunk_size == default_chunk_size(700, short_base.sim.n_ticks + 1) == 88
    assert mc_plan(short_base, DISTS[:1], samples=700, seed=1, chunk_size=5).chunk_size == 5
    traced = mc_plan(short_base, DISTS[:1], samples=700, seed=1, traces=True)
    assert traced.chunk_size == plan_mod.MIN_CHUNK_SIZE  # traces are held per chunk
    with pytest.raises(ParameterError, match="chunk_size = 0: valid range"):
        mc_plan(short_base, DISTS[:1], samples=7, seed=1, chunk_size=0)
    with pytest.raises(ParameterError, match="chunk_size = True"):
        StudyPlan(kind="mc", name="x", base=short_base, variants=(Variant(()),),
                  chunk_size=True)


def test_the_table_does_not_depend_on_the_chunking(short_base):
    """One chunk, chunks of 3 and one run at a time: the same rows, bit for bit — with
    valid rows, out-of-range values (a negative mass) and models too stiff for the
    automatic sub-steps (over the cap: refused before they run) among them."""
    from flexarm.studies.sweep import sweep_plan

    axes = ["plant.link.tip_mass=-1.0,1.5,2.5", "plant.link.stiffness=100.0,200.0,1e12",
            "plant.motor.inertia=0.003,0.005"]
    tables = [run_plan(sweep_plan(short_base, axes, chunk_size=size)).table
              for size in (None, 3, 1)]
    for t in tables[1:]:
        pd.testing.assert_frame_equal(tables[0], t, check_exact=True)
    t = tables[0]
    reasons = t.loc[t.status == "invalid", "message"]
    assert reasons.str.contains("too stiff").sum() == 4   # c = 1e12 with a valid mass
    assert reasons.str.contains("tip_mass").sum() == 6    # m = −1, any c
    assert (t.status == "completed").sum() == 8


# ------------------------------------------------------------------ lazy Monte Carlo samples
def test_monte_carlo_samples_are_made_on_demand(short_base):
    d = [parse_distribution(x) for x in DISTS]
    p = mc_plan(short_base, d, samples=9, seed=3, chunk_size=4)
    assert isinstance(p.variants, LazyVariants) and len(p.variants) == 9
    eager = [sample_variant(short_base, d, 3, k) for k in range(9)]
    assert list(p.variants) == eager
    assert p.variants[-1] == eager[8] and p.variants[2:5] == tuple(eager[2:5])
    assert p.chunk(2) == (8, (eager[8],)) and p.chunk_runs(2) == 1
    with pytest.raises(IndexError):
        p.variants[9]
    # the key follows what makes the samples, exactly
    same = mc_plan(short_base, d, samples=9, seed=3, chunk_size=4)
    assert same.key() == p.key()
    for other in (mc_plan(short_base, d, samples=9, seed=4, chunk_size=4),
                  mc_plan(short_base, d, samples=10, seed=3, chunk_size=4),
                  mc_plan(short_base, ["plant.link.tip_mass=relnormal(60.000000001%)",
                                       DISTS[1]], samples=9, seed=3, chunk_size=4)):
        assert other.key() != p.key()


# ------------------------------------------------------------------ rates in one pass
def _jacobians_by_hand(p):
    """The Jacobians at rest column by column through the Python-side right-hand side."""
    n = model.state_size(p)
    out = np.zeros((2, n, n))
    for contact in (0, 1):
        mode = np.array([contact, 1], dtype=np.int64)
        f0 = np.zeros(n)
        model.rhs(np.zeros(n), mode, 0.0, p, f0)
        for j in range(n):
            xj = np.zeros(n)
            xj[j] += 1e-7
            fj = np.zeros(n)
            model.rhs(xj, mode, 0.0, p, fj)
            out[contact, :, j] = (fj - f0) / 1e-7
    return out


def _plants(link_model: str, n: int):
    base = plant_preset("paper", contact_ratio=0.8, link_model=link_model)
    rng = np.random.default_rng(5)
    out = []
    for _ in range(n):
        link = base.link.model_copy(update={
            "tip_mass": base.link.tip_mass * rng.uniform(0.5, 1.5),
            "stiffness": base.link.stiffness * rng.uniform(0.5, 2.0)})
        out.append(model.plant_vector(base.model_copy(update={"link": link})))
    return np.stack(out)


@pytest.mark.parametrize("link_model", ["lumped", "beam"])
def test_rest_jacobians_are_the_finite_differences_by_hand(link_model):
    P = _plants(link_model, 6)
    n = model.state_size(P[0])
    jac = np.zeros((len(P), 2, n, n))
    model.compiled(P[0]).rest_jacobians(P, 1e-7, jac)
    for i, p in enumerate(P):
        np.testing.assert_array_equal(jac[i], _jacobians_by_hand(p))  # element by element
    rates = model.fastest_rates(P)
    by_hand = [max(np.max(np.abs(np.linalg.eigvals(a))) for a in _jacobians_by_hand(p))
               for p in P]
    np.testing.assert_array_equal(rates, by_hand)
    assert [model.fastest_rate(p) for p in P] == list(rates)


def test_substep_counts_are_choose_substeps_row_by_row():
    P = _plants("lumped", 4)
    stiff = P[0].copy()
    stiff[model.P_KIND + 0] = stiff[model.P_KIND]  # same kind
    from flexarm.plant.layout import P_C

    stiff[P_C] = 1e12  # far above the sub-step cap
    P = np.vstack([P, model.with_derived(stiff)[None]])
    s = SimSettings()
    counts, errors = substep_counts(P, s)
    for i in range(4):
        assert counts[i] == choose_substeps(P[i], s) and errors[i] == ""
    with pytest.raises(ParameterError) as exc:
        choose_substeps(P[4], s)
    assert counts[4] == 0 and errors[4] == str(exc.value) and "too stiff" in errors[4]
    given = SimSettings(substeps=3)
    assert substep_counts(P, given)[0].tolist() == [3] * 5


def test_prepared_batch_with_given_vectors_equals_its_own(short_base):
    from flexarm.sim.batch import prepare_batch

    ss = [perturb(short_base, [f"plant.link.tip_mass={m!r}"]) for m in (1.0, 2.0, 3.0)]
    args = ([s.plant for s in ss], [s.controller for s in ss], short_base.sim)
    own = prepare_batch(*args)
    P = np.stack([model.plant_vector(s.plant) for s in ss])
    given = prepare_batch(*args, vectors=P, substeps=substep_counts(P, short_base.sim)[0])
    for a, b in zip(own.arrays, given.arrays, strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ParameterError, match="substeps must be 3 counts"):
        prepare_batch(*args, vectors=P, substeps=np.zeros(3))
