"""``flexarm run``, ``show``, ``validate``, ``replay``: one scenario, its run and its files."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

from ._common import (
    _compile_notice,
    _output,
    EXIT_SIM_FAILED,
    _Exit,
    _METRIC_ROWS,
    _QUIET,
    _SET,
    _VERBOSE,
    _console,
    _errors,
    _fmt,
    _is_netcdf,
    _load,
    _quiet,
    _text,
)


def run(
    scenario: str = typer.Argument(
        ..., help="A shipped scenario name (see `flexarm list`) or a .toml file."),
    set_: list[str] | None = _SET,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of a table."),
    output: Path | None = typer.Option(
        None, "--output", "-o", metavar="PATH",
        help="A path ending in .nc: write the traces with provenance as NetCDF (replay it with "
             "`flexarm replay`). Any other path: a directory for fig7/fig8/fig9 PNGs, "
             "metrics.json and the resolved scenario.toml."),
    csv: Path | None = typer.Option(None, "--csv", metavar="FILE",
                                    help="Also write the traces as CSV (for a spreadsheet)."),
    strict: bool = typer.Option(False, "--strict", help="Exit 1 when the task failed (a task "
                                "verdict: no contact, force not regulated, saturated, λ̂ at a "
                                "bound, tracking), not only when the simulation did."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Simulate a scenario and print the paper's metrics (eqs. 54–55 and more) and the task
    verdicts (flexarm.analysis.verdict)."""
    with _errors(verbose):
        from ..jobs import run as run_job  # deferred: keeps --help fast

        quiet = _quiet(quiet)
        s = _load(scenario, set_)
        # outputs are checked before the run: a bad path fails fast and writes nothing
        if output is not None:
            _output(output, directory=not _is_netcdf(output))
        if csv is not None:
            _output(csv, directory=False)
        _compile_notice(s, verbose=verbose, quiet=quiet)
        result = run_job(s)  # flexarm.run: the command is a layer over it
        summary = record = result.metrics  # flexarm run --json's object
        verdict = result.verdict
        if as_json:
            typer.echo(json.dumps(summary))
        else:
            from rich.table import Table

            table = Table(title=s.name, title_justify="left")
            table.add_column("metric")
            table.add_column("value", justify="right")
            table.add_column("unit")
            for key, label, unit in _METRIC_ROWS:
                table.add_row(*map(_text, (label, _fmt(record[key]), unit)))
            console = _console()
            if s.description and not quiet:
                console.print(s.description, markup=False)
            console.print(table)
            console.print(result.message, markup=False)
            console.print(verdict.line(), markup=False, soft_wrap=True)
        written = []
        if output is not None:
            written += _write_run_output(result, s, output, summary)
        if csv is not None:
            from ..io.results import write_csv  # deferred: keeps --help fast

            written.append(write_csv(result, csv))
        if written and not (as_json or quiet):
            _console().print("wrote: " + ", ".join(str(p) for p in written), markup=False)
        if not result.success:
            raise _Exit(EXIT_SIM_FAILED, f"{s.name}: {result.message}", "simulation failed")
        if strict and not verdict.passed:
            raise _Exit(EXIT_SIM_FAILED, f"{s.name}: " + "; ".join(verdict.failures),
                        "task failed (--strict)")


def _write_run_output(result, s, output: Path, summary: dict) -> list[Path]:
    """``-o``: a NetCDF file (path ending in .nc) or a directory of figures + metrics."""
    import shlex

    command = shlex.join(["flexarm", *sys.argv[1:]])
    if _is_netcdf(output):
        from ..io.results import write_netcdf  # deferred: keeps --help fast

        return [write_netcdf(result, s, output, command=command)]
    from ..io.results import provenance, write_text  # deferred: keeps --help fast
    from ..io.scenario import scenario_to_toml  # deferred: keeps --help fast
    from ..figures.runs import save_figures  # deferred: keeps --help fast

    paths = save_figures(result, output)
    prov = {k: v for k, v in provenance(s, result, command=command).items()
            if k not in ("scenario_toml", "verdict")}  # the verdict is in the summary
    paths.append(write_text(Path(output) / "metrics.json",
                            json.dumps({**summary, "provenance": prov}, indent=2) + "\n"))
    paths.append(write_text(Path(output) / "scenario.toml", scenario_to_toml(s)))
    return paths


def show(
    scenario: str = typer.Argument(..., help="A shipped scenario name or a .toml file."),
    set_: list[str] | None = _SET,
    verbose: bool = _VERBOSE,
):
    """Print the resolved scenario as TOML (every default filled in, SI units)."""
    with _errors(verbose):
        from ..io.scenario import scenario_to_toml  # deferred: keeps --help fast

        sys.stdout.write(scenario_to_toml(_load(scenario, set_)))


def validate(
    files: list[str] = typer.Argument(..., metavar="FILE...", help="Scenario .toml files "
                                      "(or shipped names)."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Check scenario files: unknown keys, types, ranges (exit 2 with the first bad file)."""
    with _errors(verbose):
        from ..io.scenario import load_scenario  # deferred: keeps --help fast

        for item in files:
            s = load_scenario(item)
            if not _quiet(quiet):
                typer.echo(f"ok: {item} (scenario {s.name})")


def replay_(
    file: Path = typer.Argument(..., metavar="RUN.nc",
                                help="A result file of `flexarm run -o RUN.nc`."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Rerun a recorded run from its stored scenario; exit 1 unless every signal matches exactly."""
    with _errors(verbose):
        from ..io.results import replay  # deferred: keeps --help fast

        report = replay(file)
        recorded = report.recorded
        if report.identical:
            if not _quiet(quiet):
                typer.echo(f"identical: {report.scenario}, all {len(report.compared)} variables "
                           f"match bit for bit (recorded {recorded.get('created')} with flexarm "
                           f"{recorded.get('flexarm_version')})")
            return
        for line in report.mismatches:
            typer.echo(f"  {line}", err=True)
        raise _Exit(EXIT_SIM_FAILED, f"replay of {file} differs in {len(report.mismatches)} of "
                                     f"{len(report.compared)} variables")
