"""A study's chunk built with the fast perturbation (flexarm.io.perturber) gives the rows of
the generic flexarm.io.perturber.perturb, bit for bit, an invalid sample's message included."""

from __future__ import annotations

import pandas as pd

import flexarm.io.perturber as perturber_module
from flexarm.io.perturber import perturb
from flexarm.studies.chunk import run_chunk
from flexarm.studies.montecarlo import mc_plan
from flexarm.studies.plan import Variant


def test_a_chunk_runs_the_same_rows_on_the_fast_path(short_base, monkeypatch):
    plan = mc_plan(short_base, ["plant.link.tip_mass=rel(5%)", "plant.motor.inertia=rel(5%)",
                                "plant.motor.viscous_friction=rel(5%)"], samples=5, seed=7)
    bad = Variant(overrides=("plant.motor.inertia=0.004", "plant.link.tip_mass=-2.0"),
                  params={"plant.link.tip_mass": -2.0}, label="bad")
    variants = [*plan.variants[:3], bad, *plan.variants[3:]]
    fast, _ = run_chunk(short_base, variants, 0)
    monkeypatch.setattr(perturber_module.Perturber, "__call__",
                        lambda self, ov: perturb(self.base, ov))
    generic, _ = run_chunk(short_base, variants, 0)
    pd.testing.assert_frame_equal(fast, generic, check_exact=True)
    assert list(fast["status"]).count("invalid") == 1
    message = fast.loc[fast["label"] == "bad", "message"].iloc[0]
    assert "plant.link.tip_mass" in message and "-2.0" in message
