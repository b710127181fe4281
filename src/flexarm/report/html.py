"""The report as one self-contained HTML page (figures embedded as base64 PNG, no scripts)."""

from __future__ import annotations

import base64
from html import escape
from pathlib import Path

from ..io.results import check_writable, write_text
from .captions import caption
from .tables import run_table

VERDICT_CLASS = {"reproduced": "ok", "differs": "differs", "not supported": "bad",
                 "not checked": "unchecked"}

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 1100px;
       margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.55em; } h2 { border-bottom: 2px solid #ddd; padding-bottom: .2em;
       margin-top: 2.2em; } h3 { font-size: 1.05em; margin-bottom: .3em; }
table { border-collapse: collapse; width: 100%; margin: .6em 0 1.2em; font-size: .92em; }
th, td { border: 1px solid #ccc; padding: .35em .5em; vertical-align: top; text-align: left; }
th { background: #f3f3f3; }
.verdict { font-weight: 600; white-space: nowrap; }
.ok { background: #e3f4e1; color: #1b5e20; } .differs { background: #fff4d6; color: #7a4f00; }
.bad { background: #fde2e1; color: #8e1b1b; } .unchecked { background: #eee; color: #555; }
.unavailable { background: #eef2f8; border-left: 4px solid #7a8ca8; padding: .6em 1em; }
.paper { background: #fafafa; border-left: 4px solid #bbb; padding: .6em 1em; }
.quick { background: #fff4d6; border: 1px solid #e0c060; padding: .6em 1em; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #555; }
.summary span { display: inline-block; margin-right: 1em; padding: .15em .6em; border-radius: 3px; }
pre { background: #f6f6f6; padding: .8em; overflow-x: auto; font-size: .85em; }
"""


def _img(name: str, png: bytes, section) -> str:
    data = base64.b64encode(png).decode("ascii")
    alt = f"{section.section}: our {name}"
    text = caption(name, section.section, section.title)
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{escape(alt)}" '
            f'data-figure="{escape(name)}"><figcaption>{escape(text)}</figcaption></figure>')


def _claims_table(claims) -> str:
    rows = [('<table class="claims"><thead><tr><th>where</th><th>claim of the paper</th>'
            '<th>paper</th><th>ours</th><th>verdict</th><th>tolerance</th><th>reason</th>'
            "</tr></thead><tbody>")]
    for c in claims:
        cls = VERDICT_CLASS.get(c.verdict, "unchecked")
        rows.append(
            f'<tr class="claim" data-verdict="{escape(c.verdict)}"><td>{escape(c.section)}</td>'
            f"<td>{escape(c.text)}</td><td>{escape(c.paper)}</td><td>{escape(c.ours)}</td>"
            f'<td class="verdict {cls}">{escape(c.verdict)}</td><td>{escape(c.tolerance)}</td>'
            f"<td>{escape(c.reason)}</td></tr>")
    rows.append("</tbody></table>")
    return "\n".join(rows)


def _frame_html(table) -> str:
    if table is None:
        return ""
    to_html = getattr(table, "to_html", None)
    if to_html is None:
        return f"<pre>{escape(str(table))}</pre>"

    rows = len(table) if hasattr(table, "__len__") else "?"
    shown, same = run_table(table)
    import pandas as pd

    # an index that says something is a column (a named index would be a second header row
    # of empty cells); a plain 0…n−1 is filler
    if not isinstance(shown.index, pd.RangeIndex) or any(shown.index.names):
        shown = shown.reset_index()
    constants = ("<p>Same in every run: " + escape(", ".join(
        f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in same.items()))
        + "</p>") if same else ""
    return (f"<details><summary>Runs ({rows} rows)</summary>" + constants
            + shown.to_html(float_format=lambda v: f"{v:.4g}", border=0, classes="runs",
                            index=False)
            + "</details>")


def _anchor(section) -> str:
    return "sec-" + "".join(ch if ch.isalnum() else "-" for ch in section.key)


def render_html(report) -> str:
    """The report as an HTML string."""
    counts = report.verdict_counts()
    out = ['<!DOCTYPE html>', '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{escape(report.title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{escape(report.title)}</h1>",
           ("<p>Each claim of the paper beside our number and a verdict: <b>reproduced</b> "
           "(within the tolerance stated on the claim), <b>differs</b> (outside it; for a "
           "qualitative claim: the direction holds, the margin does not), <b>not supported</b> "
           "(our run contradicts the statement), with the reason when known.</p>"),
           '<p class="summary">' + "".join(
               f'<span class="{VERDICT_CLASS[v]}">{n} {escape(v)}</span>'
               for v, n in counts.items()) + "</p>"]
    if report.quick:
        out.append('<p class="quick">Quick mode: the studies ran shortened. Their numbers are a '
                   "smoke test, not comparable with the paper's.</p>")
    out.append("<nav><ul>" + "".join(
        f'<li><a href="#{_anchor(s)}">{escape(s.section)} {escape(s.title)}</a></li>'
        for s in report.sections) + '<li><a href="#readings">Modelling readings</a></li>'
        '<li><a href="#provenance">Provenance</a></li></ul></nav>')
    for s in report.sections:
        out.append(f'<section id="{_anchor(s)}" data-key="{escape(s.key)}">'
                   f"<h2>{escape(s.section)} {escape(s.title)}</h2>")
        if s.unavailable:
            out.append(f'<p class="unavailable">{escape(s.unavailable)}</p></section>')
            continue
        if s.paper_figure:
            out.append('<h3>The paper\'s figure (described: we have no image of it)</h3>'
                       f'<p class="paper">{escape(s.paper_figure)}</p>')
        if s.images:
            out.append("<h3>Ours</h3>")
            out.extend(_img(name, png, s) for name, png in s.images.items())
        out.append("<h3>Claims</h3>" + _claims_table(s.claims))
        if s.study.notes:
            out.append("<ul>" + "".join(f"<li>{escape(n)}</li>" for n in s.study.notes) + "</ul>")
        out.append(_frame_html(s.study.table))
        out.append("</section>")
    out.append('<section id="readings"><h2>Modelling readings used</h2><p>The paper is read '
               "as the checked model (spec) says; these are the readings behind every run.</p>"
               "<table><thead><tr><th>topic</th><th>reading</th><th>spec</th></tr></thead>"
               "<tbody>" + "".join(
                   f"<tr><td>{escape(t)}</td><td>{escape(r)}</td><td>{escape(w)}</td></tr>"
                   for t, r, w in report.readings) + "</tbody></table></section>")
    out.append('<section id="provenance"><h2>Provenance</h2><table><tbody>' + "".join(
        f"<tr><th>{escape(k)}</th><td>{escape(str(v))}</td></tr>"
        for k, v in report.provenance.items()) + "</tbody></table>")
    for name, text in report.scenarios.items():
        out.append(f"<details><summary>scenario {escape(name)} (resolved TOML)</summary>"
                   f"<pre>{escape(text)}</pre></details>")
    out.append("</section></body></html>")
    return "\n".join(out) + "\n"


def write_html(report, directory) -> Path:
    """Write ``report.html`` into ``directory`` (created if needed), atomically."""
    directory = check_writable(directory, directory=True)
    return write_text(Path(directory) / "report.html", render_html(report))
