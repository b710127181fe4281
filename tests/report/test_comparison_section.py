"""The report's comparison section: the Table III observer contrast and a note per controller."""

from flexarm.evaluation.compare import DEFAULT_CONTROLLERS
from flexarm.report.comparison import KEY, comparison_study


def test_comparison_study_short():
    rep = comparison_study(duration=5.0, robustness=False)
    assert rep.name == KEY and "responses" in rep.figures
    (claim,) = rep.claims
    assert claim.section == "Table III" and claim.tolerance
    assert claim.verdict in ("reproduced", "differs") and (claim.verdict == "reproduced"
                                                           or claim.reason)
    for name in DEFAULT_CONTROLLERS:
        assert any(n.startswith(f"{name}: e_p") for n in rep.notes)
    assert set(rep.table["controller"]) == set(DEFAULT_CONTROLLERS)
