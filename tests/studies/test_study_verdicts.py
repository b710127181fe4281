"""Study tables carry a column per task verdict; summaries the fraction of runs passing each."""

from __future__ import annotations

import pytest

from flexarm.analysis.verdict import VERDICT_COLUMNS, summary_fractions


def test_study_rows_have_a_column_per_verdict_and_the_summary_fractions(short_base):
    from flexarm.io.scenario import apply_overrides
    from flexarm.studies.runner import Variant, run_chunk, summarize

    # 6 s: the force has settled within 10 % of F_d over the last second (at 5 s it has not,
    # and the row says so — the kernel judges the last second, not only F_e(t_f))
    base = apply_overrides(short_base, ["sim.duration=6.0"])
    variants = [Variant(overrides=()),
                Variant(overrides=("plant.environment.surface_angle_deg=40",)),
                Variant(overrides=("plant.link.tip_mass=-1",))]  # invalid
    df, _ = run_chunk(base, variants, 0)
    assert list(df["status"]) == ["completed", "completed", "invalid"]
    for col in VERDICT_COLUMNS:
        assert df[col].dtype == bool
    assert df["verdict_passed"].tolist() == [True, False, False]
    assert df["verdict_contact_made"].tolist() == [True, False, False]
    assert "never touched the surface" in df["verdict_failures"][1]
    fr = summarize(df)["verdicts"]
    assert fr == summary_fractions(df)
    assert fr["passed"] == pytest.approx(1 / 3) and fr["contact_made"] == pytest.approx(1 / 3)
