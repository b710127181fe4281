"""``flexarm compare``: controllers side by side on one scenario (flexarm.evaluation.compare)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from ._common import (
    _QUIET,
    _SET,
    _VERBOSE,
    _console,
    _errors,
    _fmt,
    _load,
    _output,
    _quiet,
    _text,
)

_DEFAULT_HELP = ("Controller name (built in, or registered under the entry-point group "
                 "flexarm.controllers). Repeatable. Default: apidsmc, apidsmc-no-do, "
                 "apidsmc-fixed, rigid-impedance, explicit-force.")
_HEADERS = (("e_p_deg", "e_p [deg]"), ("e_f_N", "e_f [N]"), ("rmsv_V", "RMSV [V]"),
            ("u_max_V", "max|u| [V]"), ("time_saturated_s", "t_sat [s]"),
            ("force_error_final_pct", "F err(t_f) [%]"),
            ("worst_deviation_deg", "worst dev [deg]"),
            ("fraction_diverged", "diverged (battery)"),
            ("mc_fraction_diverged", "diverged (MC)"))


def compare_(
    scenario: str = typer.Argument(..., help="A shipped scenario name or a .toml file."),
    controller: list[str] | None = typer.Option(None, "--controller", "-c", metavar="NAME",
                                                help=_DEFAULT_HELP),
    set_: list[str] | None = _SET,
    robustness: bool = typer.Option(False, "--robustness", help="Also run the §6.2–6.5 "
                                    "battery (true plant perturbed, design model kept)."),
    mc: int = typer.Option(0, "--mc", metavar="N", min=0,
                           help="Also a Monte Carlo over the true plant with N samples."),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the Monte Carlo."),
    output: Path | None = typer.Option(None, "--output", "-o", metavar="DIR",
                                       help="Write compare.json, compare.csv and the figures."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object keyed by "
                                 "controller name instead of a table."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Run several controllers through the paper's evaluation of one scenario."""
    with _errors(verbose):
        from ..evaluation.compare import DEFAULT_CONTROLLERS, compare  # deferred: keeps --help fast

        quiet = _quiet(quiet)
        s = _load(scenario, set_)
        names = list(controller) if controller else list(DEFAULT_CONTROLLERS)
        err = _console(stderr=True)

        def ready():  # after every controller was built and checked: nothing written before
            if output is not None:
                _output(output)

        def progress(line: str):
            if not quiet:
                err.print(line, markup=False)

        comparison = compare(s, names, robustness=robustness, mc=mc, seed=seed,
                             progress=progress, on_ready=ready)
        payload = comparison.to_json()
        if as_json:
            typer.echo(json.dumps(payload))
        else:
            _print_table(comparison)
        if output is not None:
            written = _write(comparison, payload, output)
            if not (as_json or quiet):
                _console().print("wrote: " + ", ".join(map(str, written)), markup=False)


def _print_table(comparison) -> None:
    from rich.table import Table

    df = comparison.table()
    table = Table(title=f"{comparison.scenario.name}: controllers compared",
                  title_justify="left")
    table.add_column("controller")
    table.add_column("run")
    table.add_column("status")
    cols = [(k, h) for k, h in _HEADERS if k in df.columns]
    for _, h in cols:
        table.add_column(h, justify="right")
    for _, row in df.iterrows():
        table.add_row(*map(_text, (row["controller"], row["run"], row["status"],
                                   *(_fmt(_plain(row[k])) for k, _ in cols))))
    _console().print(table)


def _plain(x):
    x = float(x)
    return None if x != x else x


def _write(comparison, payload, output: Path) -> list[Path]:
    from ..figures.compare import mc_boxplots, responses  # deferred: keeps --help fast
    from ..io.results import write_text  # deferred: keeps --help fast
    from ..figures.runs import save_figures  # deferred: keeps --help fast

    out = Path(output)
    written = [write_text(out / "compare.json", json.dumps(payload, indent=2) + "\n"),
               write_text(out / "compare.csv", comparison.table().to_csv(index=False))]
    figures = {"responses": responses(comparison)}
    if any(cr.mc is not None for cr in comparison.runs.values()):
        figures["mc_boxplots"] = mc_boxplots(comparison)
    return written + save_figures(figures, out)
