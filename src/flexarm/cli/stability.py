"""``flexarm stability``: the paper's §4 conditions and bounds for a scenario."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from ._common import (
    _compile_notice,
    _output,
    EXIT_SIM_FAILED,
    _Exit,
    _SET,
    _VERBOSE,
    _console,
    _errors,
    _fmt,
    _load,
    _text,
)


def stability_(
    scenario: str = typer.Argument(..., help="A shipped scenario name or a .toml file."),
    set_: list[str] | None = _SET,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of a table."),
    output: Path | None = typer.Option(
        None, "--output", "-o", metavar="DIR",
        help="Write stability.png (|ẽ|, |σ| against the bounds) and stability.json into DIR."),
    t_start: float | None = typer.Option(
        None, "--from", metavar="SECONDS",
        help="Start of the window of μ and the sups \\[s] (default: the scenario's t_p)."),
    verbose: bool = _VERBOSE,
):
    """The paper's §4 conditions and bounds (eqs. 48–53) beside the simulated sups (SI)."""
    with _errors(verbose):
        # deferred: keeps --help fast
        from ..analysis.stability import scenario_stability, stability_figure
        from ..io.results import write_text  # deferred: keeps --help fast

        s = _load(scenario, set_)
        if output is not None:
            _output(output)
        _compile_notice(s, verbose=verbose)
        report, traces, result = scenario_stability(s, t_start=t_start)
        record = report.to_dict()
        if as_json:
            typer.echo(json.dumps(record))
        else:
            from rich.table import Table

            table = Table(title=f"{s.name}: §4 stability (window {report.window_start:g}–"
                          f"{report.window_end:g} s, e from {report.e_source})",
                          title_justify="left")
            for head in ("quantity", "value", "unit / verdict"):
                table.add_column(head)
            rows = (("k_s − ½ > 0", report.k_s_margin, "holds" if report.k_s_condition
                     else "FAILS"),
                    ("∂p/∂σ − 1 > 0", report.observer_margin, "holds"
                     if report.observer_condition else "FAILS"),
                    ("μ = max |ė| (48)", report.mu, "rad/s³"),
                    ("γ (52)", record["gamma"], "bound on |ẽ|"),
                    ("sup |ẽ|", report.sup_e_tilde,
                     "rad/s², within γ" if report.e_tilde_bound_holds else "rad/s², ABOVE γ"),
                    ("σ bound (53)", record["sigma_bound"], "rad/s"),
                    ("sup |σ|", report.sup_sigma,
                     "rad/s, within (53)" if report.sigma_bound_holds else "rad/s, ABOVE (53)"))
            for label, value, unit in rows:
                table.add_row(*map(_text, (label, _fmt(value), unit)))
            _console().print(table)
            _console().print(result.message, markup=False)
        if output is not None:
            from ..figures.runs import save_figures  # deferred: keeps --help fast

            save_figures({"stability": stability_figure(report, traces)}, output)
            write_text(Path(output) / "stability.json", json.dumps(record, indent=2) + "\n")
        if not result.success:
            raise _Exit(EXIT_SIM_FAILED, f"{s.name}: {result.message}", "simulation failed")
