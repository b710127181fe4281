"""``flexarm report`` and ``flexarm table3``: the paper's reproduction."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from .. import __version__
from ..scenarios import PAPER_RUNS as TABLE3_SCENARIOS
from ._common import (
    _compile_notice,
    _output,
    EXIT_SIM_FAILED,
    _Exit,
    _QUIET,
    _VERBOSE,
    _console,
    _errors,
    _fmt,
    _quiet,
    _text,
)

TABLE3_COLUMNS = (("e_p_deg", "e_p [deg]"), ("e_f_N", "e_f [N]"), ("rmse", "RMSE"),
                  ("rmsv_V", "RMSV [V]"))

TABLE3_EXTRA = (("u_max_V", "max |u| [V]"), ("force_final_N", "F_e(t_f) [N]"),
                ("lambda_hat_final", "λ̂(t_f)"), ("status", "status"))


def report_(
    output: Path = typer.Option(..., "--output", "-o", metavar="DIR",
                                help="Directory for report.html (self-contained), report.md and "
                                     "its PNG figures."),
    quick: bool = typer.Option(False, "--quick", help="Shorter runs and fewer of them (a smoke "
                               "test: numbers are not comparable with the paper's)."),
    workers: int | None = typer.Option(None, "--workers", min=1,
                                       help="Parallel workers for the studies."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Run every paper scenario and study; write the reproduction report (HTML + Markdown)."""
    with _errors(verbose):
        from ..report import build_report, write_html, write_markdown  # deferred: keeps --help fast

        _output(output)
        console = _console(stderr=True)
        show = not _quiet(quiet) and console.is_terminal
        if show:
            from rich.progress import (BarColumn, Progress, SpinnerColumn, TextColumn,
                                       TimeElapsedColumn)

            with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                          TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                          console=console, transient=True) as bar:
                task = bar.add_task("report", total=None)

                def step(label: str, done: int, total: int):
                    bar.update(task, description=label, completed=done, total=total)

                report = build_report(quick=quick, workers=workers, on_step=step)
        else:
            report = build_report(quick=quick, workers=workers)
        html = write_html(report, output)
        md = write_markdown(report, output)
        if not _quiet(quiet):
            counts = report.verdict_counts()
            typer.echo(f"wrote {html} and {md}: " + ", ".join(
                f"{n} {v}" for v, n in counts.items() if n))
            for section in report.unavailable:
                typer.echo(f"  {section}", err=True)


def _relative(ours: float | None, paper: float) -> tuple[str, str]:
    """(our number, its relative difference from the paper's)."""
    if ours is None:
        return "—", ""
    return f"{ours:.4f}", f"{100.0 * (ours - paper) / paper:+.0f} %"


def table3(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of a table."),
    output: Path | None = typer.Option(
        None, "--output", "-o", metavar="DIR",
        help="Save fig14/fig15 PNGs (with vs without DO) per λ into DIR."),
    verbose: bool = _VERBOSE,
):
    """Run the four paper scenarios and print Table III beside ours (λ = 0.8 and 0.7).

    The paper's header is garbled; it is read as (e_p, e_f, RMSE, RMSV) (spec §6).
    Table III does not state λ, so both λ are shown, each number with its relative
    difference from the paper's.
    """
    with _errors(verbose):
        from ..analysis.metrics import TABLE_III  # deferred: keeps --help fast
        # deferred: keeps --help fast
        from ..io.scenario import load_scenario, run_scenario, scenario_metrics

        if output is not None:
            _output(output)
        ours: dict = {}
        results: dict = {}
        failed = []
        for lam, names in TABLE3_SCENARIOS.items():
            for key, name in zip(("with_do", "without_do"), names, strict=False):
                s = load_scenario(name)
                _compile_notice(s, verbose=verbose)  # once: the four share one kernel
                r = run_scenario(s)
                results[(lam, key)] = r
                ours[(lam, key)] = scenario_metrics(s, r).to_dict()
                if not r.success:
                    failed.append(f"{name}: {r.message}")
        if as_json:
            typer.echo(json.dumps({
                "paper": TABLE_III,
                "ours": {f"lambda={lam:g}": {key: ours[(lam, key)] for key in TABLE_III}
                         for lam in TABLE3_SCENARIOS},
                "columns": "e_p_deg, e_f_N, rmse, rmsv_V (Table III header read as in spec §6)",
                "flexarm_version": __version__,
            }))
        else:
            from rich.table import Table

            console = _console()
            for key, label in (("with_do", "APIDSMC equipped by DO"),
                               ("without_do", "APIDSMC without DO")):
                paper = TABLE_III[key]
                table = Table(title=f"Table III, {label}", title_justify="left")
                table.add_column("metric")
                table.add_column("paper", justify="right")
                for lam in TABLE3_SCENARIOS:
                    table.add_column(f"ours λ = {lam:g}", justify="right")
                    table.add_column("Δ", justify="right")
                for column, head in TABLE3_COLUMNS:
                    cells = []
                    for lam in TABLE3_SCENARIOS:
                        cells += list(_relative(ours[(lam, key)][column], paper[column]))
                    table.add_row(*map(_text, (head, f"{paper[column]:.4f}", *cells)))
                table.add_section()
                for column, head in TABLE3_EXTRA:
                    cells = []
                    for lam in TABLE3_SCENARIOS:
                        cells += [_fmt(ours[(lam, key)][column]), ""]
                    table.add_row(*map(_text, (head, "", *cells)))
                console.print(table)
            console.print("Table III's header is garbled in the paper; read as (e_p, e_f, RMSE, "
                          "RMSV) (spec §6). Its λ is not stated: both are shown. RMSE adds "
                          "degrees to newtons. Δ: relative difference from the paper's number.",
                          markup=False)
        if output is not None:
            from ..figures.runs import save_figures  # deferred: keeps --help fast

            for lam in TABLE3_SCENARIOS:
                save_figures((results[(lam, "with_do")], results[(lam, "without_do")]), output,
                             prefix=f"lambda{int(round(lam * 10)):02d}-")
        if failed:
            raise _Exit(EXIT_SIM_FAILED, "; ".join(failed), "simulation failed")
