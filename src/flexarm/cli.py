"""``flexarm``: a thin command line over scenarios, the engine, metrics, result files, the report.

Commands: ``run``, ``show``, ``validate``, ``list``, ``table3``, ``stability``, ``replay``,
``report``, ``versions``, and the option ``--version``.

Exit codes: 0 success; 1 a simulation that did not complete (diverged/failed), a replay
that did not match, or an unexpected error; 2 bad input (a parameter out of range, an
unknown scenario, a bad ``--set``, a malformed or missing file, an output that cannot be
written; also typer's own usage errors). Errors are one line on stderr; ``-v`` shows the
traceback. ``-q`` silences progress and informational lines (results still print).

Heavy modules (numba, the engine, matplotlib, xarray) are imported inside the commands,
so ``flexarm --version`` stays fast (tests/cli check that ``import flexarm.cli`` imports
none of them).
"""

from __future__ import annotations

import json
import sys
import traceback
from contextlib import contextmanager
from pathlib import Path

import typer

EXIT_SIM_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT

#: the paper scenarios behind Table III, (with DO, without DO) per λ
from .scenarios import PAPER_RUNS as TABLE3_SCENARIOS  # noqa: E402
TABLE3_COLUMNS = (("e_p_deg", "e_p [deg]"), ("e_f_N", "e_f [N]"), ("rmse", "RMSE"),
                  ("rmsv_V", "RMSV [V]"))
TABLE3_EXTRA = (("u_max_V", "max |u| [V]"), ("force_final_N", "F_e(t_f) [N]"),
                ("lambda_hat_final", "λ̂(t_f)"), ("status", "status"))

app = typer.Typer(
    name="flexarm",
    help="Simulate a flexible arm in contact with its environment (APIDSMC + DO).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)

_state = {"verbose": False, "quiet": False}

_VERBOSE = typer.Option(False, "--verbose", "-v", help="Show tracebacks on errors.")
_QUIET = typer.Option(False, "--quiet", "-q", help="No progress or informational output.")
_SET = typer.Option(None, "--set", "-s", metavar="KEY=VALUE",
                    help="Override a scenario key, e.g. plant.environment.contact_ratio=0.7 "
                         "(value: a TOML literal). Repeatable.")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class _Exit(Exception):
    """Leave with ``code`` after printing ``flexarm: <label>: <message>`` on stderr."""

    def __init__(self, code: int, message: str | None = None, label: str = "error"):
        self.code, self.message, self.label = code, message, label


@contextmanager
def _errors(verbose: bool):
    """Map exceptions to one line on stderr and an exit code."""
    from .errors import ParameterError, SimulationError

    verbose = verbose or _state["verbose"]
    try:
        yield
    except _Exit as exc:
        if exc.message:
            typer.echo(f"flexarm: {exc.label}: {_one_line(exc.message)}", err=True)
        raise typer.Exit(exc.code) from None
    except (ParameterError, FileNotFoundError, IsADirectoryError, NotADirectoryError,
            PermissionError) as exc:
        if verbose:
            traceback.print_exc()
        typer.echo(f"flexarm: error: {_one_line(exc)}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except SimulationError as exc:
        if verbose:
            traceback.print_exc()
        typer.echo(f"flexarm: simulation failed: {_one_line(exc)}", err=True)
        raise typer.Exit(EXIT_SIM_FAILED) from None
    except KeyboardInterrupt:
        # Ctrl-C: one line and the shell's code for SIGINT; files being written are removed
        # (flexarm._atomic), a study resumes where it stopped
        typer.echo("flexarm: interrupted", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except (typer.Exit, typer.Abort):
        raise
    except OSError as exc:  # a write that failed half-way (disk full, I/O error): exit 1
        if verbose:
            traceback.print_exc()
        typer.echo(f"flexarm: error: {type(exc).__name__}: {_one_line(exc)} (nothing was left "
                   "half-written)", err=True)
        raise typer.Exit(EXIT_SIM_FAILED) from None
    except Exception as exc:
        if verbose:
            traceback.print_exc()
        typer.echo(f"flexarm: error: {type(exc).__name__}: {_one_line(exc)} "
                   "(run with -v for the traceback)", err=True)
        raise typer.Exit(EXIT_SIM_FAILED) from None


def _version_callback(value: bool):
    if value:
        from . import __version__

        typer.echo(f"flexarm {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(False, "--version", callback=_version_callback, is_eager=True,
                                 help="Print the version and exit."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Simulate a single-link flexible arm touching its environment at an unknown point."""
    _state["verbose"] = verbose
    _state["quiet"] = quiet


def _quiet(quiet: bool) -> bool:
    return quiet or _state["quiet"]


def _load(scenario: str, sets: list[str] | None):
    from .io.scenario import apply_overrides, load_scenario

    s = load_scenario(scenario)
    return apply_overrides(s, sets) if sets else s


def _console(stderr: bool = False):
    from rich.console import Console

    return Console(stderr=stderr, highlight=False, soft_wrap=False)


_METRIC_ROWS = (
    ("e_p_deg", "e_p (eq. 54, free-motion tracking)", "deg"),
    ("e_f_N", "e_f (eq. 54, force regulation)", "N"),
    ("rmse", "RMSE = e_p + e_f (mixes units)", "deg+N"),
    ("rmsv_V", "RMSV (eq. 55, applied voltage)", "V"),
    ("u_max_V", "max |u|", "V"),
    ("time_saturated_s", "time at ±u_sat", "s"),
    ("t_contact_s", "first contact", "s"),
    ("n_separations", "separations", ""),
    ("force_final_N", "final force F_e(t_f)", "N"),
    ("force_error_final_pct", "final force error", "%"),
    ("lambda_hat_final", "final λ̂", ""),
    ("lambda_settle_s", "λ̂ settled (|λ̂ − λ| ≤ 0.01) from", "s"),
    ("free_tracking_error_max_deg", "max |θd − θt| before contact", "deg"),
    ("status", "status", ""),
)


def _text(value: str):
    """A table cell shown literally (no rich markup: "[deg]" is a unit, not a tag)."""
    from rich.text import Text

    return Text(value)


def _fmt(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.4f}" if abs(value) < 1e4 else f"{value:.4g}"
    return str(value)


def _is_netcdf(path: Path) -> bool:
    return path.suffix.lower() in (".nc", ".nc4", ".netcdf")


@app.command("run")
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
        from . import __version__
        from .io.results import check_writable
        from .io.scenario import run_scenario, scenario_metrics

        quiet = _quiet(quiet)
        s = _load(scenario, set_)
        # outputs are checked before the run: a bad path fails fast and writes nothing
        if output is not None:
            check_writable(output, directory=not _is_netcdf(output))
        if csv is not None:
            check_writable(csv)
        result = run_scenario(s)
        metrics = scenario_metrics(s, result)
        record = metrics.to_dict()
        from .analysis.verdict import run_verdict

        verdict = run_verdict(s, result, metrics)
        summary = {
            "scenario": s.name, **record, "message": result.message,
            "contact_ratio": s.plant.environment.contact_ratio,
            "observer": s.controller.observer, "desired_force_N": s.controller.desired_force,
            "verdict": verdict.to_dict(), "flexarm_version": __version__,
        }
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
            from .io.results import write_csv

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
        from .io.results import write_netcdf

        return [write_netcdf(result, s, output, command=command)]
    from .io.results import provenance, write_text
    from .io.scenario import scenario_to_toml
    from .plots import save_figures

    paths = save_figures(result, output)
    prov = {k: v for k, v in provenance(s, result, command=command).items()
            if k not in ("scenario_toml", "verdict")}  # the verdict is in the summary
    paths.append(write_text(Path(output) / "metrics.json",
                            json.dumps({**summary, "provenance": prov}, indent=2) + "\n"))
    paths.append(write_text(Path(output) / "scenario.toml", scenario_to_toml(s)))
    return paths


@app.command("show")
def show(
    scenario: str = typer.Argument(..., help="A shipped scenario name or a .toml file."),
    set_: list[str] | None = _SET,
    verbose: bool = _VERBOSE,
):
    """Print the resolved scenario as TOML (every default filled in, SI units)."""
    with _errors(verbose):
        from .io.scenario import scenario_to_toml

        sys.stdout.write(scenario_to_toml(_load(scenario, set_)))


def _studies() -> tuple[list[tuple[str, str]], str | None]:
    """[(name, description)] of the paper's robustness studies, or ([], why not available)."""
    try:
        from .studies.paper import PAPER_STUDIES
    except ImportError as exc:
        return [], f"not available ({exc})"
    if isinstance(PAPER_STUDIES, dict):
        items = list(PAPER_STUDIES.items())
    else:
        items = [(getattr(x, "name", x), x) for x in PAPER_STUDIES]
    out = []
    for name, value in items:
        text = value if isinstance(value, str) else (
            getattr(value, "title", None) or getattr(value, "description", None)
            or getattr(value, "section", None) or "")
        out.append((str(name), str(text) if text != name else ""))
    return out, None


@app.command("list")
def list_(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    verbose: bool = _VERBOSE,
):
    """List the shipped scenarios and the paper's robustness studies."""
    with _errors(verbose):
        from .io.scenario import list_scenarios, load_scenario

        names = list_scenarios()
        scenarios = [(name, load_scenario(name).description) for name in names]
        studies, missing = _studies()
        if as_json:
            typer.echo(json.dumps({"scenarios": dict(scenarios), "studies": dict(studies),
                                   "studies_unavailable": missing}))
            return
        width = max((len(n) for n, _ in [*scenarios, *studies]), default=0)
        typer.echo("scenarios (flexarm run NAME):")
        for name, text in scenarios:
            typer.echo(f"  {name:<{width}}  {text}")
        if missing:
            typer.echo(f"studies: {missing}")
        else:
            typer.echo("studies (paper §6.2–6.6):")
            for name, text in studies:
                typer.echo(f"  {name:<{width}}  {text}".rstrip())


@app.command("validate")
def validate(
    files: list[str] = typer.Argument(..., metavar="FILE...", help="Scenario .toml files "
                                      "(or shipped names)."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Check scenario files: unknown keys, types, ranges (exit 2 with the first bad file)."""
    with _errors(verbose):
        from .io.scenario import load_scenario

        for item in files:
            s = load_scenario(item)
            if not _quiet(quiet):
                typer.echo(f"ok: {item} (scenario {s.name})")


@app.command("versions")
def versions_(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    verbose: bool = _VERBOSE,
):
    """Print the environment: Python, platform, flexarm and its dependencies."""
    with _errors(verbose):
        from .io.results import versions

        v = versions()
        if as_json:
            typer.echo(json.dumps(v))
            return
        width = max(map(len, v))
        for key, value in v.items():
            typer.echo(f"{key:<{width}}  {value}")


@app.command("replay")
def replay_(
    file: Path = typer.Argument(..., metavar="RUN.nc",
                                help="A result file of `flexarm run -o RUN.nc`."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Rerun a recorded run from its stored scenario; exit 1 unless every signal matches exactly."""
    with _errors(verbose):
        from .io.results import replay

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


@app.command("report")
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
        from .io.results import check_writable
        from .report import build_report, write_html, write_markdown

        check_writable(output, directory=True)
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


@app.command("table3")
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
        from . import __version__
        from .analysis.metrics import TABLE_III
        from .io.results import check_writable
        from .io.scenario import load_scenario, run_scenario, scenario_metrics

        if output is not None:
            check_writable(output, directory=True)
        ours: dict = {}
        results: dict = {}
        failed = []
        for lam, names in TABLE3_SCENARIOS.items():
            for key, name in zip(("with_do", "without_do"), names, strict=False):
                s = load_scenario(name)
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
            from .plots import save_figures

            for lam in TABLE3_SCENARIOS:
                save_figures((results[(lam, "with_do")], results[(lam, "without_do")]), output,
                             prefix=f"lambda{int(round(lam * 10)):02d}-")
        if failed:
            raise _Exit(EXIT_SIM_FAILED, "; ".join(failed), "simulation failed")


@app.command("stability")
def stability_(
    scenario: str = typer.Argument(..., help="A shipped scenario name or a .toml file."),
    set_: list[str] | None = _SET,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of a table."),
    output: Path | None = typer.Option(
        None, "--output", "-o", metavar="DIR",
        help="Write stability.png (|ẽ|, |σ| against the bounds) and stability.json into DIR."),
    t_start: float | None = typer.Option(
        None, "--from", metavar="SECONDS",
        help="Start of the window of μ and the sups [s] (default: the scenario's t_p)."),
    verbose: bool = _VERBOSE,
):
    """The paper's §4 conditions and bounds (eqs. 48–53) beside the simulated sups (SI)."""
    with _errors(verbose):
        from .analysis.stability import scenario_stability, stability_figure
        from .io.results import check_writable, write_text

        s = _load(scenario, set_)
        if output is not None:
            check_writable(output, directory=True)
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
            from .plots import save_figures

            save_figures({"stability": stability_figure(report, traces)}, output)
            write_text(Path(output) / "stability.json", json.dumps(record, indent=2) + "\n")
        if not result.success:
            raise _Exit(EXIT_SIM_FAILED, f"{s.name}: {result.message}", "simulation failed")


# Further command groups (the robustness studies) register themselves below this line.
from .studies.cli import register as _register_studies  # noqa: E402  (only imports typer)

_register_studies(app)
