"""A chunk prepared and tabulated as whole columns gives the rows of the per-variant path,
bit for bit: Monte Carlo draws made together, plant numbers perturbed together with their
plant vectors from the base's, controller vectors shared, verdicts judged on columns, the
frame built once — invalid rows (out of range, a model's own check, an initial contact, too
stiff) with their reasons."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import flexarm.io.perturber as perturber_module
from flexarm.errors import ParameterError
from flexarm.analysis.verdict import VERDICT_COLUMNS, verdict_from_metrics, verdict_passes
from flexarm.io.perturber import Perturber, perturb, plant_fields
from flexarm.io.scenario import apply_overrides
from flexarm.plant import lumped
from flexarm.plant.model import plant_vector
from flexarm.sim.batch import METRIC_NAMES, prepare_batch
from flexarm.sim.engine import metric_config, metric_configs
from flexarm.studies.chunk import _columns, head_columns, run_chunk
from flexarm.studies.montecarlo import (
    SampleBlock,
    _spawn_states,
    mc_plan,
    parse_distribution,
    sample_variant,
)
from flexarm.studies.plan import Variant

WIDE = ["plant.link.tip_mass=relnormal(80%)", "plant.link.stiffness=uniform(10, 4e6)",
        "plant.environment.stiffness=rel(30%)",
        "plant.environment.surface_angle=normal(0.05, 0.2)"]


# ------------------------------------------------------------------ draws made together
@pytest.mark.parametrize("seed", [0, 1, 12345, 2**32 + 5, 2**64 + 3, 2**200 + 11])
def test_spawned_states_are_numpys_seed_sequences(seed):
    ks = np.array([0, 1, 2, 31, 1000, 2**31, 2**32 - 1, 9_999_999], dtype=np.int64)
    ours = _spawn_states(seed, ks)
    for k, row in zip(ks.tolist(), ours, strict=True):
        theirs = np.random.SeedSequence(seed, spawn_key=(k,)).generate_state(4, np.uint64)
        np.testing.assert_array_equal(row, theirs)


@pytest.mark.parametrize("seed", [0, 7, 2**64 + 3])
def test_a_block_of_samples_is_the_samples_one_by_one(short_base, seed):
    dists = [parse_distribution(d) for d in [*WIDE, "plant.motor.inertia=rel(5%)"]]
    plan = mc_plan(short_base, dists, samples=300, seed=seed, chunk_size=128)
    for i in range(plan.n_chunks):
        start, block = plan.chunk_block(i)
        assert isinstance(block, SampleBlock) and start == plan.chunk_start(i)
        eager = [sample_variant(short_base, dists, seed, k) for k in
                 range(start, start + plan.chunk_runs(i))]
        assert list(block) == eager and block[-1] == eager[-1]
        keys, values = block.plant_numbers()
        assert keys == tuple(d.key for d in dists)
        assert values.tolist() == [[v.params[k] for k in keys] for v in eager]
        head = pd.DataFrame(head_columns(block, start))
        assert head["run"].tolist() == head["sample"].tolist() == [v.sample for v in eager]
        assert head["label"].tolist() == block.labels() == [v.label for v in eager]
        assert (head["seed"] == seed).all()


# ------------------------------------------------------------------ verdicts on columns
def _metric_rows(n, rng):
    """Metrics around every verdict's edge, NaN and infinities among them."""
    pick = lambda *xs: rng.choice(np.array(xs, dtype=float), n)  # noqa: E731
    m = {k: rng.normal(0.0, 1.0, n) for k in METRIC_NAMES}
    m["force_error_last_max_N"] = pick(0.0, 1.9, 2.0, 2.0000001, 50.0, np.nan, np.inf)
    m["force_final_N"] = pick(20.0, 21.9, 22.0, 22.1, 18.0, np.nan, -np.inf, 1e308)
    m["t_contact_s"] = pick(0.5, 1.0, np.nan, np.inf)
    m["time_saturated_s"] = pick(0.0, 0.5, 0.5000001, np.nan, 3.0)
    m["lambda_hat_final"] = pick(0.2, 0.2 + 1e-9, 0.2 + 2e-9, 0.5, 0.95, 0.95 - 5e-10, np.nan)
    m["free_tracking_error_max_deg"] = pick(0.1, 2.0, 2.0000001, np.nan, -np.inf)
    status = rng.choice(np.array(["completed", "diverged", "failed"], dtype=object), n,
                        p=[0.8, 0.1, 0.1])
    return m, status


@pytest.mark.parametrize("kind", ["apidsmc", "pd"])
def test_verdicts_on_columns_are_the_verdicts_row_by_row(short_base, kind):
    scenario = short_base if kind == "apidsmc" else apply_overrides(
        short_base, ["controller.kind=\"pd\""])
    rng = np.random.default_rng(11)
    m, status = _metric_rows(4000, rng)
    ok = verdict_passes(m, status, scenario)
    by_row = [verdict_from_metrics({**{k: a[i] for k, a in m.items()},
                                    "status": status[i]}, scenario) for i in range(len(ok))]
    assert ok.tolist() == [v.passed for v in by_row]
    assert 0 < ok.sum() < len(ok)  # both kinds of rows were judged
    for v in (v for v, good in zip(by_row, ok, strict=True) if good):
        assert all(v.columns()[c] for c in VERDICT_COLUMNS) and not v.failures


# ------------------------------------------------------------------ plant numbers together
def test_plant_rows_are_the_perturbers_samples_with_their_vectors(short_base):
    kv = apply_overrides(short_base, ["plant.link.kelvin_voigt=true"])  # τ follows m, c, ξ
    keys = ("plant.link.tip_mass", "plant.link.damping_ratio", "plant.motor.inertia",
            "plant.environment.stiffness", "plant.environment.surface_angle")
    fields = plant_fields(keys)
    assert fields == tuple(tuple(k.split(".")[1:]) for k in keys)
    rng = np.random.default_rng(3)
    b = [kv.plant.link.tip_mass, kv.plant.motor.inertia, kv.plant.environment.stiffness]
    values = np.column_stack([b[0] * rng.uniform(-0.2, 2.0, 40), rng.uniform(-0.1, 1.1, 40),
                              b[1] * rng.uniform(0.5, 1.5, 40), b[2] * rng.uniform(-0.1, 2, 40),
                              rng.normal(0.1, 0.3, 40)])
    scenarios, P = Perturber(kv).plant_rows(fields, values)
    assert P is not None
    valid = 0
    for i, row in enumerate(values.tolist()):
        over = [f"{k}={v!r}" for k, v in zip(keys, row, strict=True)]
        try:
            want = perturb(kv, over)
        except ParameterError:  # the generic path refuses it: so does the fast one
            assert scenarios[i] is None
            continue
        valid += 1
        assert scenarios[i] == want
        assert P[i].tobytes() == plant_vector(want.plant).tobytes()
    assert 5 < valid < 40
    # a model whose plant_array is not its common slots and derived slots: made one by one
    assert plant_fields(["plant.link.tip_mass", "plant.link.tip_mass"]) is None
    assert plant_fields(["plant.link.kelvin_voigt"]) is None
    assert plant_fields(["design.link.tip_mass"]) is None
    assert plant_fields(["plant.environment.contact_ratio"]) is None  # the model's, unread


def test_plant_vectors_are_made_one_by_one_for_another_plant_array(short_base, monkeypatch):
    own = lumped.plant_array

    def shifted(plant):  # a model tail from a link field, outside with_derived
        p = own(plant)
        p[-1] += plant.link.tip_mass
        return p

    monkeypatch.setattr(lumped, "plant_array", shifted)
    fields = plant_fields(["plant.link.tip_mass"])
    scenarios, P = Perturber(short_base).plant_rows(fields, np.array([[1.5], [2.5]]))
    assert P is None and all(s is not None for s in scenarios)


# ------------------------------------------------------------------ one chunk, three paths
def _chunk_variants(base):
    plan = mc_plan(base, WIDE, samples=48, seed=5, chunk_size=48)
    start, block = plan.chunk_block(0)
    lam = Variant(overrides=("plant.environment.contact_ratio=1.05",),
                  label="at the tip")
    stiff = Variant(overrides=("plant.link.stiffness=1e12",),
                    label="too stiff")
    return block, [*block, lam, stiff]


def test_a_chunk_on_columns_is_the_chunk_variant_by_variant(short_base, monkeypatch):
    block, variants = _chunk_variants(short_base)
    columns, _ = run_chunk(short_base, block, 0)
    listed, _ = run_chunk(short_base, variants, 0)
    pd.testing.assert_frame_equal(columns, listed.iloc[:len(block)], check_exact=True)
    # the per-variant path: every sample through Perturber.__call__, vectors one by one
    monkeypatch.setattr(perturber_module.Perturber, "plant_rows",
                        lambda self, fields, values: ([None] * len(values), None))
    one_by_one, _ = run_chunk(short_base, variants, 0)
    pd.testing.assert_frame_equal(listed, one_by_one, check_exact=True)
    reasons = listed.loc[listed.status == "invalid", "message"]
    assert reasons.str.contains("tip_mass").any()          # a field's range
    assert "contact_ratio" in listed["message"].iloc[-2]   # the lumped model's λ < 1
    assert reasons.str.contains("initial state").any()     # starts on the surface
    assert listed["message"].iloc[-1].count("too stiff") == 1
    assert (listed.status == "completed").sum() > 5
    assert (listed.loc[listed.status == "invalid", "verdict_failures"] == "invalid").all()


# ------------------------------------------------------------------ batch arrays shared
def test_controller_vectors_that_read_the_plant_are_made_row_by_row(short_base, monkeypatch):
    from flexarm.control.apidsmc import APIDSMC

    ss = [perturb(short_base, [f"plant.link.tip_mass={m!r}", f"plant.motor.inertia={j!r}"])
          for m, j in ((1.0, 0.003), (2.0, 0.004), (3.0, 0.005))]
    plants = [s.plant for s in ss]
    ctrl = short_base.controller
    shared = prepare_batch(plants, ctrl, short_base.sim).arrays
    for i, pl in enumerate(plants):
        np.testing.assert_array_equal(shared.CP[i], ctrl.parameter_vector(pl, short_base.sim))
    own = APIDSMC.parameter_vector

    def reads_plant(self, plant, settings):
        cp = own(self, plant, settings)
        cp[-1] = plant.motor.inertia  # depends on the true plant
        return cp

    monkeypatch.setattr(APIDSMC, "parameter_vector", reads_plant)
    CP = prepare_batch(plants, ctrl, short_base.sim).arrays.CP
    assert CP[:, -1].tolist() == [0.003, 0.004, 0.005]
    names = tuple(ctrl.internal_names)
    P = np.stack([plant_vector(p) for p in plants])
    windows = (short_base.metrics.t_c, short_base.metrics.t_p)
    np.testing.assert_array_equal(
        metric_configs(plants, P, [ctrl] * 3, names, short_base.sim, windows),
        np.stack([metric_config(p, P[i], ctrl, names, short_base.sim, windows)
                  for i, p in enumerate(plants)]))


# ------------------------------------------------------------------ the table's own columns
@pytest.mark.parametrize("params", [
    [{"a": 1.5, "b": 2, "c": True, "d": "x"}, {"a": -0.0, "b": 3, "c": False, "d": "y"}],
    [{"a": 1.5}, {"a": 2}],                         # int and float: float64
    [{"a": None}, {"a": None}],                     # nothing set: object
    [{}, {"s": 0.5}, {"s": 0.25, "t": "u"}],        # keys some rows lack (robust corners)
    [{"a": np.float64(1.0)}, {"a": 2.0}],           # numpy scalars
])
def test_head_columns_are_typed_as_the_rows_frame(params):
    variants = [Variant(overrides=(), params=p, label=f"v{i}", seed=None if i else 3,
                        sample=None if i else 0) for i, p in enumerate(params)]
    rows = [{"run": 10 + i, "label": v.label, **v.params,
             "seed": -1 if v.seed is None else v.seed,
             "sample": -1 if v.sample is None else v.sample} for i, v in enumerate(variants)]
    want = _columns(pd.DataFrame(rows))
    got = pd.DataFrame(head_columns(variants, 10))
    pd.testing.assert_frame_equal(got, want, check_exact=True)
