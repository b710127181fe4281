"""The reproduction report: files, claims with verdicts, missing sections, studies picked up."""

from __future__ import annotations

import re
import sys
import types

import pytest


from flexarm.analysis.claims import VERDICTS, Claim, StudyReport

def test_report_command_writes_html_and_markdown(quick_report):
    out, proc = quick_report
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout and "reproduced" in proc.stdout
    assert "\r" not in proc.stderr and "━" not in proc.stderr  # no progress bar off a TTY
    assert (out / "report.html").is_file() and (out / "report.md").is_file()
    assert not list(out.rglob("*.tmp"))


def test_html_is_self_contained_and_every_claim_has_a_verdict(quick_report):
    out, _ = quick_report
    html = (out / "report.html").read_text()
    srcs = re.findall(r'<img [^>]*src="([^"]+)"', html)
    assert len(srcs) >= 8 and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(?:src|href)="(?:https?:|file:|//)', html)
    rows = re.findall(r'<tr class="claim" data-verdict="([^"]+)">', html)
    assert len(rows) >= 20 and set(rows) <= set(VERDICTS)
    for section in ("Table III", "§6.1", "§6.2", "§6.3", "§6.4", "§6.5", "§6.6"):
        assert f"<h2>{section} " in html, section
    assert "Modelling readings used" in html and "Provenance" in html
    assert "quick" in html.lower()


def test_markdown_figures_exist_beside_it(quick_report):
    out, _ = quick_report
    md = (out / "report.md").read_text()
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", md)
    assert len(refs) >= 8
    for ref in refs:
        png = out / ref
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", ref
    assert md.count("**reproduced**") + md.count("**differs**") + md.count("**not supported**") \
        >= 20


def _fake_studies(monkeypatch, calls):
    """Install stand-ins for flexarm.studies.paper and flexarm.evaluation.beyond_design."""
    from matplotlib.figure import Figure

    def study(name, *, workers=None, scheduler=None, progress=False, duration=None):
        calls.append((name, duration, progress))
        if name == "motor":
            raise RuntimeError("boom")
        fig = Figure(figsize=(2, 1))
        fig.subplots().plot([0, 1], [0, 1])
        return StudyReport(name=name, section="§x", title=f"fake {name}",
                           claims=[Claim("§x", f"claim of {name}", "1", "1", "reproduced")],
                           figures={"f": fig}, notes=[f"note {name}"])

    def evaluation(*, duration=10.0):
        calls.append(("beyond", duration, None))
        return StudyReport(name="beyond", section="Beyond", title="fake beyond",
                           claims=[Claim("b", "beyond claim", "-", "x", "not checked")])

    paper = types.ModuleType("flexarm.studies.paper")
    paper.run_paper_study = study
    paper.PAPER_STUDIES = ("environment", "payload", "motor", "payload-motor", "observer")
    beyond = types.ModuleType("flexarm.evaluation.beyond_design")
    beyond.run_evaluation = evaluation
    for name, mod in (("flexarm.studies", types.ModuleType("flexarm.studies")),
                      ("flexarm.studies.paper", paper),
                      ("flexarm.evaluation", types.ModuleType("flexarm.evaluation")),
                      ("flexarm.evaluation.beyond_design", beyond)):
        monkeypatch.setitem(sys.modules, name, mod)


def test_report_picks_up_the_studies_when_they_land(monkeypatch, tmp_path):
    from flexarm.report import build_report, write_html, write_markdown

    calls, steps = [], []
    _fake_studies(monkeypatch, calls)
    report = build_report(quick=True, on_step=lambda label, done, total: steps.append(label))
    assert [c[0] for c in calls] == ["environment", "payload", "motor", "payload-motor",
                                     "observer", "beyond"]
    assert all(c[1] == 6.0 for c in calls) and all(c[2] is False for c in calls[:-1])
    keys = [s.key for s in report.sections]
    assert keys == ["table3", "nominal", "environment", "payload", "motor", "payload-motor",
                    "observer-nominal", "observer", "beyond-design", "controllers", "stability",
                    "tuning"]
    motor = report.sections[keys.index("motor")]
    assert motor.unavailable == "section failed: RuntimeError: boom"
    payload = report.sections[keys.index("payload")]
    assert payload.images["f"][:4] == b"\x89PNG" and payload.claims[0].text == "claim of payload"
    html = write_html(report, tmp_path).read_text()
    assert "claim of observer" in html and "beyond claim" in html and "note payload" in html
    assert "section failed: RuntimeError: boom" in html
    md = write_markdown(report, tmp_path).read_text()
    assert "figures/payload-f.png" in md and (tmp_path / "figures" / "payload-f.png").is_file()
    assert steps[-1] == "writing" and len(steps) >= 10


def test_nominal_claims_cover_the_paper_sections(monkeypatch):
    from flexarm.report import build_report

    for name in ("flexarm.studies.paper", "flexarm.evaluation.beyond_design"):
        monkeypatch.setitem(sys.modules, name, None)  # import → ImportError
    report = build_report(quick=True)
    by_key = {s.key: s for s in report.sections}
    assert by_key["environment"].unavailable.startswith("section not available: ")
    assert len(by_key["table3"].claims) == 11  # 8 numbers + 3 with/without-DO contrasts
    assert {c.section for c in by_key["nominal"].claims} == {"§6.1"}
    assert len(by_key["observer-nominal"].claims) >= 5
    for c in report.claims():
        assert c.verdict in VERDICTS and c.tolerance, c
        if c.verdict != "reproduced":
            assert c.reason, c
    rmsv = next(c for c in by_key["table3"].claims if c.text.endswith("RMSV = 1.8618 V"))
    assert rmsv.verdict == "reproduced"  # 1.97 V vs 1.86 V
    assert {"fig7", "fig8", "fig9"} <= set(by_key["nominal"].images)
    assert any(k.startswith("fig14") for k in by_key["observer-nominal"].images)


@pytest.mark.slow
def test_full_report(tmp_path):
    """The real thing: every study at the paper's 10 s (minutes; run with -m slow)."""
    from flexarm.report import build_report, write_html

    report = build_report(quick=False)
    assert not report.quick and report.claims()
    html = write_html(report, tmp_path).read_text()
    assert html.count('<tr class="claim"') == len(report.claims())
