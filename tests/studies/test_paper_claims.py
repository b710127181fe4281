"""The paper's studies (§6.2–§6.6): our numbers beside its claims, with the verdicts pinned.

The numbers are measured on this code with the paper's t_f = 10 s (regression pins with
explicit tolerances, not the paper's values); the verdicts say where our runs support
the paper and where not. Honest findings pinned here:

* §6.2: the worst force error at t_f is 1.65 % (F_d = 15 N, k_e −10 %), above the
  paper's 1.14 %, although the perturbation itself moves the final force by ≤ 0.65 %
  of F_d (the nominal run is still 1.0 % off at F_d = 15 N: the slow integral mode).
* §6.3: m −50 % deviates 2.29° from the nominal run before contact (paper: 0.7°).
* §6.4/§6.5: a true v below the nominal (−20 %, or −10 % with m −25 %) ends in a
  saturated limit cycle that loses the contact force; restricted to v ≥ v_n (the cases
  the paper names) the deviations are 0.70° and 0.59° (paper: 0.8°, 0.5°).
* §6.6: with the observer e_p, RMSV and the free-motion error are smaller, e_f is not.
"""

from __future__ import annotations

import pytest

from flexarm.analysis.claims import Claim, StudyReport
from flexarm.studies.paper import PAPER_STUDIES, run_paper_study

#: study → [(claim-text fragment, verdict)] in order
VERDICTS = {
    "environment": [("1.14 %", "differs")],
    "payload": [("almost 0.7°", "not supported"), ("largest deviation", "reproduced"),
                ("less than 0.7°", "not supported"), ("force regulation is zero", "differs")],
    "motor": [("is 0.8°", "not supported"), ("largest deviation", "not supported"),
              ("less than 0.8°", "not supported"), ("restricted to v ≥ v_n", "reproduced"),
              ("force regulation is zero", "not supported"),
              ("zero (restricted to v ≥ v_n)", "differs")],
    "payload-motor": [("almost 0.5°", "not supported"), ("largest deviation", "not supported"),
                      ("less than 0.6°", "not supported"),
                      ("restricted to v ≥ v_n", "reproduced"),
                      ("force regulation is zero", "not supported"),
                      ("zero (restricted to v ≥ v_n)", "differs")],
    "observer": [("tracking error e_p", "reproduced"), ("force-regulation error e_f",
                                                         "not supported"),
                 ("RMSV", "reproduced"), ("before contact", "reproduced"),
                 ("saturation", "reproduced")],
}


@pytest.fixture(scope="module")
def reports():
    return {name: run_paper_study(name) for name in PAPER_STUDIES}


@pytest.mark.parametrize("name", list(PAPER_STUDIES))
def test_report_shape(reports, name):
    r = reports[name]
    assert isinstance(r, StudyReport) and r.name == name
    assert r.section == PAPER_STUDIES[name].section
    assert all(isinstance(c, Claim) for c in r.claims)
    assert list(r.figures) == [PAPER_STUDIES[name].figure]
    fig = r.figures[PAPER_STUDIES[name].figure]
    assert len(fig.axes) == (5 if name == "observer" else 4)
    assert (r.table["status"] != "invalid").all()


@pytest.mark.parametrize("name", list(PAPER_STUDIES))
def test_verdicts(reports, name):
    got = [(c.text, c.verdict) for c in reports[name].claims]
    assert len(got) == len(VERDICTS[name])
    for (text, verdict), (fragment, expected) in zip(got, VERDICTS[name], strict=True):
        assert fragment in text, (text, fragment)
        assert verdict == expected, (text, verdict)


def _table(reports, name):
    return reports[name].table.set_index("label")


def test_environment_numbers(reports):
    t = _table(reports, "environment")
    assert len(t) == 27 and (t["status"] == "completed").all()
    assert t["force_error_abs_pct"].max() == pytest.approx(1.647, abs=0.01)
    assert t["force_change_pct"].max() == pytest.approx(0.645, abs=0.01)
    # the environment does not act before contact: free motion is unchanged
    assert t["free_deviation_deg"].max() < 1e-6


def test_payload_numbers(reports):
    t = _table(reports, "payload")
    assert t.loc["m -50 %", "free_deviation_deg"] == pytest.approx(2.294, abs=0.02)
    assert t.loc["m +50 %", "free_deviation_deg"] == pytest.approx(0.336, abs=0.01)
    assert t.loc["nominal", "free_deviation_deg"] == 0.0
    assert (t["force_error_abs_pct"] < 1.0).all()


def test_motor_numbers(reports):
    t = _table(reports, "motor")
    assert t.loc["J -20 %, v +20 %", "free_deviation_deg"] == pytest.approx(0.704, abs=0.01)
    assert t.loc["J +20 %, v +20 %", "free_deviation_deg"] == pytest.approx(0.696, abs=0.01)
    assert t.loc["v -20 %", "free_deviation_deg"] > 5.0
    assert t.loc["v -20 %", "time_saturated_s"] > 0.5   # a saturated limit cycle
    assert t.loc["v -20 %", "force_final_N"] < 1.0       # contact lost at t_f


def test_payload_motor_numbers(reports):
    t = _table(reports, "payload-motor")
    assert t.loc["m -25 %", "free_deviation_deg"] == pytest.approx(0.594, abs=0.01)
    assert t.loc["m -25 %, v +10 %", "free_deviation_deg"] == pytest.approx(0.412, abs=0.01)
    assert t.loc["m -25 %, v -10 %", "free_deviation_deg"] > 5.0


def test_observer_numbers(reports):
    t = _table(reports, "observer")
    assert t.loc["with DO", "e_p_deg"] == pytest.approx(0.1235, rel=1e-3)
    assert t.loc["without DO", "e_p_deg"] == pytest.approx(0.3125, rel=1e-3)


def test_unknown_study_and_short_duration_are_named():
    from flexarm.errors import ParameterError

    with pytest.raises(ParameterError, match="valid studies are environment"):
        run_paper_study("weight")
    with pytest.raises(ParameterError, match=r"duration = 3\.0"):
        run_paper_study("payload", duration=3.0)


def test_payload_deviation_is_split_into_ramp_and_approach(reports):
    """The 2.29° of §6.3 builds up near the surface: 0.25 s before contact it is ≈ 1.0°."""
    t = reports["payload"].table
    pert = t[t["run"] != t["nominal_run"]]
    early = pert["free_deviation_early_deg"].max()
    assert early == pytest.approx(1.009, abs=0.01)
    assert early < pert["free_deviation_deg"].max()
    assert any("0.25 s before the first contact" in n for n in reports["payload"].notes)
