"""The report's tuned-gains section: built from the stored tuning result, its studies run on
the stored gains (not Table II's), verdicts that follow the numbers."""

from __future__ import annotations

import pytest

from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario, scenario_metrics
from flexarm.report.tuning import (CLAIM_STUDIES, TABLE_III, claims_comparison, gain_sets,
                                   load_result, tuning_study)
from flexarm.tuning.recipes import recipe


def test_the_stored_result_is_the_recipes_and_loads():
    r = load_result()
    keys = [p.split("=")[0] for p in recipe("paper-claims")["params"]]
    assert set(r["best_params"]) == set(r["baseline_params"]) == set(keys)
    assert r["n_trials"] >= 400 and r["n_runs_per_trial"] == 21
    assert r["objective"] == recipe("paper-claims")["objective"]
    assert r["no_worse"] == recipe("paper-claims")["no_worse"]
    tuned = apply_overrides(load_scenario("paper-08"), gain_sets(r))   # validates
    assert tuned.controller.k_s == pytest.approx(r["best_params"]["controller.k_s"])
    assert r["baseline_params"]["controller.k_s"] == load_scenario("paper-08").controller.k_s


def test_section_runs_the_studies_on_the_stored_gains(tmp_path):
    r = load_result()
    numbers = claims_comparison(r, duration=5.0)
    for which, sets in (("table2", []), ("tuned", gain_sets(r))):
        s = apply_overrides(load_scenario("paper-08"), [*sets, "sim.duration=5.0"])
        single = scenario_metrics(s, run_scenario(s))
        for name, *_ in CLAIM_STUDIES:
            assert numbers[which][name]["nominal"]["e_p_deg"] == pytest.approx(
                single.e_p_deg, rel=1e-12)
    assert numbers["tuned"]["payload"] != numbers["table2"]["payload"]
    rep = tuning_study(duration=5.0, result=r)
    assert len(rep.claims) == len(CLAIM_STUDIES) + 1
    for c, (name, _, bound, _) in zip(rep.claims, CLAIM_STUDIES, strict=False):
        n = numbers["tuned"][name]
        ok = n["deviation_deg"] <= bound and not (n["n_not_completed"] + n["n_contact_lost"])
        assert (c.verdict == "reproduced") == ok and (ok or c.reason)
    worse = [k for k, _, _ in TABLE_III if numbers["tuned"]["payload"]["nominal"][k]
             > numbers["table2"]["payload"]["nominal"][k]]
    assert (rep.claims[-1].verdict == "reproduced") == (not worse)
    q = list(rep.table["quantity"])
    assert q[:len(r["best_params"])] == list(r["best_params"])
    assert any(x.startswith("§6.4") for x in q) and "nominal RMSV [V]" in q
    assert any("Regenerate" in n for n in rep.notes)
