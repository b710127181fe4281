"""``flexarm identify`` (fit a scenario's plant to a log) and ``flexarm excite`` (an input
to record one), over :mod:`flexarm.identification`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer

from ._common import (
    EXIT_BAD_INPUT,
    EXIT_SIM_FAILED,
    _QUIET,
    _SET,
    _VERBOSE,
    _console,
    _errors,
    _Exit,
    _load,
    _output,
    _quiet,
)


def _pairs(items, option: str) -> dict[str, float]:
    out = {}
    for item in items or ():
        name, sep, raw = str(item).partition("=")
        try:
            value = float(raw)
        except ValueError:
            value = None
        if not sep or not name.strip() or value is None:
            raise _Exit(EXIT_BAD_INPUT, f"{option} {item!r}: expected NAME=NUMBER, e.g. "
                        "coupling_torque=0.05")
        out[name.strip()] = value
    return out


def _range(text: str, option: str) -> tuple[float, float]:
    parts = str(text).split(":")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise _Exit(EXIT_BAD_INPUT, f"{option} {text!r}: expected LOW:HIGH, e.g. -45:90") from None
    return low, high


def identify_(
    log: Path = typer.Argument(..., help="The log: a CSV (time, voltage, measured signals; "
                               "see docs/identify.md) or a flexarm .nc result."),
    scenario: str = typer.Option(..., "--scenario", "-S", help="The model: a shipped scenario "
                                 "name or a .toml file (its plant is the starting point)."),
    param: list[str] = typer.Option(..., "--param", "-p", metavar="KEY[=LOW:HIGH]",
                                    help="A plant key to fit, e.g. plant.link.stiffness=50:500 "
                                         "(default bounds: ÷10 … ×10 the scenario's value). "
                                         "Repeatable."),
    signals: str | None = typer.Option(None, "--signals", metavar="A,B",
                                       help="The logged signals to fit (default: all)."),
    noise: list[str] | None = typer.Option(None, "--noise", metavar="NAME=SIGMA",
                                           help="A signal's noise std in its SI unit "
                                                "(default: estimated). Repeatable."),
    weights: list[str] | None = typer.Option(None, "--weights", metavar="NAME=W",
                                             help="An extra weight on a signal's residuals "
                                                  "(default 1). Repeatable."),
    max_evaluations: int = typer.Option(600, "--max-evaluations", min=10, max=100_000,
                                        help="Most simulations the fit may take."),
    output: Path | None = typer.Option(None, "--output", "-o", metavar="DIR",
                                       help="Write identified.toml, identify.json, fit.csv "
                                            "and residuals.png into DIR."),
    set_: list[str] | None = _SET,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Fit a scenario's plant parameters to a log: estimates, 95 % intervals, fit per signal."""
    with _errors(verbose):
        # deferred: keeps --help fast
        from ..identification.fit import identify, write_identification

        quiet = _quiet(quiet)
        if output is not None:
            _output(output, create=False)  # made once the fit stands: a refusal leaves none
        s = _load(scenario, set_)
        chosen = [x.strip() for x in signals.split(",") if x.strip()] if signals else None
        ident = identify(log, s, list(param), signals=chosen, noise=_pairs(noise, "--noise"),
                         weights=_pairs(weights, "--weights"),
                         max_evaluations=max_evaluations)
        written = write_identification(ident, output) if output is not None else []
        if as_json:
            typer.echo(json.dumps(ident.to_dict()))
        else:
            from rich.table import Table

            table = Table(title=f"{log} on {s.name}", title_justify="left")
            table.add_column("key", no_wrap=True)
            for col in ("start", "estimate", "± 95 %", "std. error"):
                table.add_column(col, justify="right", no_wrap=True)
            for k in ident.keys:
                lo, hi = ident.ci95[k]
                table.add_row(k, f"{ident.starts[k]:.6g}", f"{ident.estimates[k]:.6g}",
                              f"{(hi - lo) / 2:.3g}", f"{ident.stderr[k]:.3g}")
            con = _console()
            con.print(table)
            con.print("fit: " + ", ".join(f"{n} {v:.2f} %" for n, v in ident.fit_percent.items())
                      + f"; cost {ident.cost:.6g}, {ident.n_evaluations} simulations, "
                      f"{ident.elapsed_s:.1f} s", markup=False)
            if not quiet and written:
                con.print("wrote: " + ", ".join(map(str, written)), markup=False)
        if not ident.converged:
            raise _Exit(EXIT_SIM_FAILED, f"the fit did not converge: {ident.message}",
                        "identify")


def excite_(
    scenario: str = typer.Argument(..., help="The rig's scenario: its plant, sample time, "
                                   "sensors and (default) duration."),
    kind: str = typer.Option("prbs", "--kind", help="prbs, chirp or steps."),
    amplitude: float = typer.Option(3.0, "--amplitude", help="|s| = 1 is this many volts."),
    offset: float = typer.Option(1.0, "--offset", help="A constant voltage added \\[V] (towards "
                                 "the surface for contact)."),
    duration: float | None = typer.Option(None, "--duration", help="\\[s] (default the "
                                          "scenario's)."),
    period: float = typer.Option(0.2, "--period", help="prbs and steps: seconds per level."),
    band: str = typer.Option("0.1:5", "--band", metavar="F0:F1", help="chirp: Hz."),
    seed: int = typer.Option(0, "--seed", min=0, help="prbs and steps: the sequence's seed."),
    angle_range: str = typer.Option("-45:90", "--angle-range", metavar="LOW:HIGH",
                                    help="The motor and tip angles must stay in it \\[deg]."),
    output: Path = typer.Option(..., "--output", "-o", metavar="FILE.csv",
                                help="The input: time \\[s], voltage \\[V]."),
    log_out: Path | None = typer.Option(None, "--log", metavar="FILE.csv",
                                        help="Also the simulated log, as the scenario's "
                                             "\\[sensors] measure it (a synthetic experiment)."),
    set_: list[str] | None = _SET,
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """An input for a rig (PRBS, chirp or steps within ±u_sat), simulated first on the plant."""
    with _errors(verbose):
        import numpy as np

        from ..identification.excite import excite, write_input  # deferred: keeps --help fast
        from ..identification.log import write_log  # deferred: keeps --help fast

        quiet = _quiet(quiet)
        _output(output, directory=False, create=False)
        if log_out is not None:
            _output(log_out, directory=False, create=False)
        s = _load(scenario, set_)
        e = excite(s, kind, amplitude=amplitude, offset=offset, duration=duration,
                   period=period, band=_range(band, "--band"), seed=seed,
                   angle_range_deg=_range(angle_range, "--angle-range"))
        for path in (output, log_out):
            if path is not None:
                Path(path).parent.mkdir(parents=True, exist_ok=True)
        written = [write_input(output, e.t, e.voltage)]
        if log_out is not None:
            written.append(write_log(log_out, e.t, e.voltage, e.measured()))
        if not quiet:
            sig = e.result.signals
            con = _console()
            con.print(f"{kind}: {e.t.size} samples over {e.t[-1]:g} s, u in "
                      f"[{e.voltage.min():.3g}, {e.voltage.max():.3g}] V; on {s.name}'s plant "
                      f"θm in [{math.degrees(sig['motor_angle'].min()):.1f}, "
                      f"{math.degrees(sig['motor_angle'].max()):.1f}]°, in contact "
                      f"{100 * float(np.mean(sig['contact'])):.1f} % of the time, "
                      f"|F_e| ≤ {float(np.max(np.abs(sig['contact_force']))):.3g} N",
                      markup=False)
            con.print("wrote: " + ", ".join(map(str, written)), markup=False)
