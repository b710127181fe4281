"""The evaluation beyond the design model (flexarm.evaluation.beyond_design), issue 6.

The pinned numbers were measured on this code (10 s runs, T = 1 ms); they are regression
pins of our runs, not the paper's numbers. The lumped λ = 0.8 row must be the nominal
scenario of tests/regression/test_paper_scenarios.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.analysis.claims import VERDICTS, Claim, StudyReport
from flexarm.errors import ParameterError
from flexarm.evaluation.beyond_design import METRIC_COLUMNS, run_evaluation

#: (e_p [deg], e_f [N], RMSV [V], F_e(t_f) [N], λ̂(t_f)) per case, measured here
PINNED = {
    "lumped λ=0.8": (0.12350, 0.29701, 1.96932, 20.1530, 0.8),
    "beam λ=0.8": (0.121395, 0.267018, 1.95526, 20.1505, 0.8),
    "beam λ=1 (tip)": (0.121255, 1.26067, 2.1559, 18.2609, 0.95),
    "beam λ=0.8, realistic sensing": (0.12263, 0.22856, 1.9486, 19.8537, 0.794211),
    "beam λ=1, realistic sensing": (0.122494, 1.24525, 2.14104, 18.197, 0.95),
}


@pytest.fixture(scope="module")
def report():
    return run_evaluation(duration=10.0)


def test_report_shape(report):
    assert isinstance(report, StudyReport)
    assert report.name == "beyond-design"
    assert report.claims and all(isinstance(c, Claim) and c.verdict in VERDICTS
                                 for c in report.claims)
    assert all(c.ours and c.paper and c.tolerance for c in report.claims)
    table = report.table
    for case in PINNED:
        assert case in table.index
    assert set(METRIC_COLUMNS) <= set(table.columns)
    assert (table["status"] == "completed").all()
    assert np.all(np.isfinite(table[["e_p_deg", "e_f_N", "rmsv_V", "force_final_N"]].to_numpy(
        dtype=float)))
    assert report.notes and all(isinstance(n, str) and n for n in report.notes)


@pytest.mark.parametrize("case", sorted(PINNED))
def test_pinned_metrics(report, case):
    row = report.table.loc[case]
    e_p, e_f, rmsv, f_end, lam = PINNED[case]
    assert row["e_p_deg"] == pytest.approx(e_p, rel=1e-3)
    assert row["e_f_N"] == pytest.approx(e_f, rel=1e-3)
    assert row["rmsv_V"] == pytest.approx(rmsv, rel=1e-3)
    assert row["force_final_N"] == pytest.approx(f_end, rel=1e-4)
    assert row["lambda_hat_final"] == pytest.approx(lam, abs=1e-4)


def test_what_changes_beyond_the_design_model(report):
    t = report.table
    lump, beam, tip = t.loc["lumped λ=0.8"], t.loc["beam λ=0.8"], t.loc["beam λ=1 (tip)"]
    # the beam at λ = 0.8 behaves like the design model
    assert abs(beam["force_final_N"] - lump["force_final_N"]) < 0.05
    assert abs(beam["e_p_deg"] / lump["e_p_deg"] - 1) < 0.05
    # tip contact: λ̂ pinned at its upper bound, the force settles about 9 % low
    assert tip["lambda_hat_final"] == pytest.approx(0.95, abs=1e-9)
    assert -0.10 < tip["force_error_final_pct"] / 100 < -0.07
    # inside the bounds (λ = 0.95) the beam regulates again
    assert abs(t.loc["beam λ=0.95", "force_final_N"] - 20.0) < 0.2
    # the Γ_l offset biases λ̂ by about −δ/(l F_d) = −0.0051; noise does not
    off = t.loc["beam λ=0.8, torque offset only", "lambda_hat_final"] - 0.8
    assert off == pytest.approx(-0.1 / (0.98 * 20.0), rel=0.25)
    assert abs(t.loc["beam λ=0.8, torque noise only", "lambda_hat_final"] - 0.8) < 1e-3
    # no case saturates the amplifier
    assert (t["time_saturated_s"] == 0.0).all()


def test_claim_verdicts(report):
    by_text = {c.text: c for c in report.claims}
    tip = [c for t, c in by_text.items() if "tip contact" in t]
    assert len(tip) == 1 and tip[0].verdict == "differs" and "0.95" in tip[0].reason
    at08 = [c for t, c in by_text.items() if "distributed beam at λ = 0.8" in t]
    assert len(at08) == 1 and at08[0].verdict == "reproduced"
    sat = [c for t, c in by_text.items() if "saturates" in t]
    assert sat[0].verdict == "reproduced"


def test_figures_put_lumped_and_beam_on_the_same_axes(report):
    from matplotlib.figure import Figure

    assert set(report.figures) == {"beam_vs_lumped", "realistic_sensing"}
    for fig in report.figures.values():
        assert isinstance(fig, Figure)
        for ax in fig.axes:
            labels = [ln.get_label() for ln in ax.get_lines()]
            assert "lumped λ=0.8" in labels and "beam λ=0.8" in labels


def test_quick_duration_runs_and_bad_duration_is_refused():
    rep = run_evaluation(duration=6.0)  # the report's quick mode
    assert (rep.table["status"] == "completed").all()
    for bad in (4.0, float("nan"), -1.0, "10"):
        with pytest.raises(ParameterError, match="duration"):
            run_evaluation(duration=bad)
    assert math.isfinite(rep.table.loc["beam λ=0.8", "e_f_N"])
