"""The report as Markdown, with its figures as PNG files in ``figures/`` beside it."""

from __future__ import annotations

from pathlib import Path

from ..io.results import atomic_write, check_writable, write_text

from .captions import caption
from .tables import run_table


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header, rows) -> list[str]:
    lines = ["| " + " | ".join(map(_cell, header)) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(map(_cell, row)) + " |" for row in rows]
    return [*lines, ""]


def _frame_md(table) -> list[str]:
    if table is None or not hasattr(table, "columns"):
        return []
    frame = table.reset_index() if getattr(table.index, "name", None) else table
    frame, same = run_table(frame)
    rows = [[f"{v:.4g}" if isinstance(v, float) else v for v in row]
            for row in frame.itertuples(index=False)]
    constants = ["Same in every run: " + ", ".join(
        f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in same.items()),
        ""] if same else []
    return ["### Runs", "", *constants, *_table(list(frame.columns), rows)]


def render_markdown(report, figure_dir: str = "figures") -> tuple[str, dict[str, bytes]]:
    """(Markdown text, {relative PNG path: bytes}) of the report."""
    counts = report.verdict_counts()
    files: dict[str, bytes] = {}
    md = [f"# {report.title}", "",
          ("Each claim of the paper beside our number and a verdict: **reproduced** (within the "
          "tolerance stated on the claim), **differs** (outside it; for a qualitative claim: "
          "the direction holds, the margin does not), **not supported** (our run contradicts "
          "the statement), with the reason when known."), "",
          "Verdicts: " + ", ".join(f"{n} {v}" for v, n in counts.items()), ""]
    if report.quick:
        md += [("> Quick mode: the studies ran shortened. Their numbers are a smoke test, not "
               "comparable with the paper's."), ""]
    for s in report.sections:
        md += [f"## {s.section} {s.title}", ""]
        if s.unavailable:
            md += [f"*{s.unavailable}*", ""]
            continue
        if s.paper_figure:
            md += ["**The paper's figure** (described: we have no image of it): "
                   + s.paper_figure, ""]
        for name, png in s.images.items():
            rel = f"{figure_dir}/{s.key}-{name}.png"
            files[rel] = png
            md += [f"![{s.section}: our {name}]({rel})", "",
                   f"*{caption(name, s.section, s.title)}*", ""]
        md += _table(("where", "claim of the paper", "paper", "ours", "verdict", "tolerance",
                      "reason"),
                     [(c.section, c.text, c.paper, c.ours, f"**{c.verdict}**", c.tolerance,
                       c.reason) for c in s.claims])
        md += [f"- {n}" for n in s.study.notes] + ([""] if s.study.notes else [])
        md += _frame_md(s.study.table)
    md += ["## Modelling readings used", "", *_table(("topic", "reading", "spec"),
                                                      report.readings)]
    md += ["## Provenance", "", *_table(("key", "value"), report.provenance.items())]
    for name, text in report.scenarios.items():
        md += [f"<details><summary>scenario {name} (resolved TOML)</summary>", "",
               "```toml", text.rstrip("\n"), "```", "", "</details>", ""]
    return "\n".join(md), files


def write_markdown(report, directory) -> Path:
    """Write ``report.md`` and ``figures/*.png`` into ``directory``, each file atomically."""
    directory = Path(check_writable(directory, directory=True))
    text, files = render_markdown(report)
    for rel, png in files.items():
        path = directory / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda tmp, png=png: tmp.write_bytes(png))
    return write_text(directory / "report.md", text)
