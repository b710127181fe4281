"""The report page: its size bound, the Γ_c paragraph once, units and no filler columns in the
run tables, captions that say what a figure shows and what it checks (on the quick build)."""

from __future__ import annotations

import html as html_lib
import re

from flexarm.report.tables import header, run_table, unit_of

PAGE_LIMIT = 1_500_000  # bytes (issue 14)
GAMMA_C = "No single Γ_c reproduces the whole row"


def _html(quick_report) -> str:
    out, proc = quick_report
    assert proc.returncode == 0, proc.stderr
    return (out / "report.html").read_text(encoding="utf-8")


def _run_tables(page: str) -> list[tuple[list[str], list[list[str]]]]:
    tables = []
    for body in re.findall(r'<table[^>]*class="dataframe runs">(.*?)</table>', page, re.S):
        head, rows = body.split("</thead>", 1)
        headers = [html_lib.unescape(h) for h in re.findall(r"<th[^>]*>(.*?)</th>", head)]
        cells = [[html_lib.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row)]
                 for row in re.findall(r"<tr[^>]*>(.*?)</tr>", rows, re.S)]
        tables.append((headers, cells))
    return tables


def test_the_page_is_under_its_size_limit(quick_report):
    out, _ = quick_report
    assert (out / "report.html").stat().st_size < PAGE_LIMIT


def test_the_gamma_c_paragraph_is_printed_once_and_referred_to(quick_report):
    page = _html(quick_report)
    assert page.count(GAMMA_C) == 1
    assert page.count("see the Γ_c note under Table III") >= 3


def test_run_tables_have_units_and_no_filler_columns(quick_report):
    page = _html(quick_report)
    tables = _run_tables(page)
    assert len(tables) >= 5
    headers = {h for hs, _ in tables for h in hs}
    for needed in ("e_p_deg [deg]", "e_f_N [N]", "rmsv_V [V]", "force_error_final_pct [%]",
                   "t_contact_s [s]", "plant.link.tip_mass [kg]", "plant.motor.inertia [kg·m²]",
                   "plant.link.tip_mass:pct [%]"):
        assert needed in headers, needed
    assert not headers & {"seed", "sample", "message", "e_p_deg"}
    for hs, rows in tables:
        assert "" not in hs, f"an empty header cell (an index row?) in {hs}"
        if len(rows) < 2:
            continue
        width = len(rows[0])
        assert len(hs) == width, (hs, rows[0])  # one header per column, no 0…n−1 index
        for j in range(width):
            column = {r[j] for r in rows if len(r) == width}
            assert len(column) > 1, f"constant column {hs[j - width] if hs else j}"


def test_every_figure_has_a_real_caption(quick_report):
    page = _html(quick_report)
    captions = dict(re.findall(r'data-figure="([^"]+)"><figcaption>(.*?)</figcaption>', page))
    assert len(captions) >= 13
    for name, text in captions.items():
        assert len(text) > 80, (name, text)
    for name in ("fig7", "fig10", "fig11", "fig12", "fig13", "table3"):
        assert "Checks" in captions[name], name
    assert "dash-dotted" in captions["fig12"]


def test_units_of_columns():
    assert unit_of("e_p_deg") == "deg" and unit_of("du_rms_V_per_s") == "V/s"
    assert unit_of("plant.environment.stiffness") == "N/m"
    assert unit_of("plant.motor.viscous_friction:pct") == "%"
    assert unit_of("label") is None and header("status") == "status"
    assert unit_of("k_s") is None  # a gain ending in "_s" is not a time


def test_constant_and_empty_columns_are_dropped_and_the_constants_named():
    import pandas as pd

    table = pd.DataFrame({"run": [0, 1], "e_p_deg": [0.1, 0.2], "seed": [-1, -1],
                          "message": ["", ""], "controller.desired_force": [20.0, 20.0],
                          "failure_time_s": [float("nan")] * 2})
    shown, same = run_table(table)
    assert list(shown.columns) == ["run", "e_p_deg [deg]"]
    assert same == {"controller.desired_force [N]": 20.0}
    # equal as shown (4 significant digits): filler too
    table["e_f_N"] = [1.23441, 1.23449]
    shown, same = run_table(table)
    assert "e_f_N [N]" not in shown.columns and same["e_f_N [N]"] == 1.23441
