"""Commands ``study``, ``sweep`` and ``mc``, added to a typer app by :func:`register`.

``flexarm study NAME``   one of the paper's studies (§6.2–§6.6): claims beside our numbers
``flexarm sweep SCEN``   grid or one-at-a-time sweep over scenario keys (``--grid``)
``flexarm mc SCEN``      Monte Carlo over parameter distributions (``--dist``)

Each writes its runs into an output directory (``-o``; default ``flexarm-out/…`` named
after the study), one row per run in ``runs.parquet``; the same command started again
continues an interrupted study. Exit codes as ``flexarm``'s: 0 the study ran (diverged
runs are recorded outcomes, counted in the summary), 1 an unexpected failure, 2 bad
input. Heavy modules are imported inside the commands.
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from .. import __version__
from ..errors import ParameterError
from ._common import _compile_notice, _errors, _output

__all__ = ["register"]

_OUT = typer.Option(None, "--output", "-o", metavar="DIR",
                    help="Directory of the study's files (default flexarm-out/<study>). "
                         "Rerunning the same command resumes there.")
_WORKERS = typer.Option(None, "--workers", "-w", min=1,
                        help="Local: numba threads (default all cores). With --scheduler "
                             "local: Dask worker processes.")
_SCHEDULER = typer.Option(None, "--scheduler", metavar="ADDRESS",
                          help="Run the chunks on a Dask cluster: a scheduler address "
                               "(tcp://host:8786) or 'local' for a LocalCluster. Needs "
                               "flexarm\\[dask].")  # \\[: shown literally, not rich markup
_QUIET = typer.Option(False, "--quiet", "-q", help="No progress bar; print only the summary line.")
_JSON = typer.Option(False, "--json", help="Print one JSON object instead of tables.")
_VERBOSE = typer.Option(False, "--verbose", "-v", help="Show tracebacks on errors.")
_SET = typer.Option(None, "--set", "-s", metavar="KEY=VALUE",
                    help="Override a key of the base scenario (as `flexarm run --set`).")
_CHUNK = typer.Option(None, "--chunk-size", min=1, max=100000,
                      help="Runs per compiled batch (and per part file) \\[default: about two "
                           "seconds of compute, fewer when that makes under 8 chunks, "
                           "at least 32 runs; 32 with --traces].")
_TRACES = typer.Option(False, "--traces", help="Also keep full traces (NetCDF, traces/).")


def _console():
    from rich.console import Console

    return Console(highlight=False, soft_wrap=False)


def _text(value):
    from rich.text import Text

    return Text(str(value))


def _progress(quiet: bool, as_json: bool) -> bool:
    return not (quiet or as_json)


def _print_claims(report, console) -> None:
    from rich.table import Table

    table = Table(title=f"{report.section} {report.title} ({report.name})", title_justify="left",
                  show_lines=True)
    for col in ("§", "claim", "paper", "ours", "verdict"):
        table.add_column(col, overflow="fold")
    for c in report.claims:
        verdict = c.verdict + (f": {c.reason}" if c.reason else "")
        table.add_row(*map(_text, (c.section, c.text, c.paper, c.ours, verdict)))
    console.print(table)
    for note in report.notes:
        console.print(f"note: {note}", markup=False)
    bad = [c for c in report.claims if c.verdict != "reproduced"]
    if bad:
        console.print(f"{len(bad)} of {len(report.claims)} claims are not reproduced by our "
                      "runs (see the verdicts above).", markup=False)
    else:
        console.print(f"all {len(report.claims)} claims reproduced.", markup=False)


def _print_summary(summary: dict, console, title: str) -> None:
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    for col in ("metric", "mean", "std", "min", "median", "p95", "max"):
        table.add_column(col, justify="right" if col != "metric" else "left")
    for name, st in summary["metrics"].items():
        if st is None:
            table.add_row(_text(name), *[_text("—")] * 6)
            continue
        table.add_row(_text(name), *(_text(f"{st[k]:.4g}") for k in
                                     ("mean", "std", "min", "median", "p95", "max")))
    console.print(table)
    fr = summary["fractions"]
    console.print("outcomes: " + ", ".join(f"{k} {100 * v:.1f} %" for k, v in fr.items()),
                  markup=False)
    verdicts = summary.get("verdicts")
    if verdicts:
        console.print("task verdicts (fraction of runs passing): " + ", ".join(
            f"{k} {100 * v:.1f} %" for k, v in verdicts.items()), markup=False)
    model = summary.get("controller_model")
    if model:
        mismatch = model["mismatch"]
        console.print(f"controller's model: {model['model']}; stated mismatch: "
                      f"{mismatch if isinstance(mismatch, str) else ', '.join(mismatch)}",
                      markup=False)
    worst = summary["worst"]
    if worst["runs"]:
        console.print(f"worst by {worst['by']}:", markup=False)
        for r in worst["runs"]:
            params = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}"
                               for k, v in r.items()
                               if k not in ("run", worst["by"], "seed", "sample"))
            seed = f" seed {r['seed']} sample {r['sample']}" if r["sample"] >= 0 else ""
            console.print(f"  run {r['run']}: {worst['by']} = {r[worst['by']]:.4g}  "
                          f"({params}){seed}", markup=False)
    for r in summary["not_completed"][:10]:
        console.print(f"  run {r['run']}: {r['status']} {r['message']}".rstrip(), markup=False)


def _finish(result, summary, as_json: bool, quiet: bool, title: str, extra: dict | None = None):
    if as_json:
        typer.echo(json.dumps({"study": result.plan.name, "kind": result.plan.kind,
                               "directory": str(result.directory), "key": result.plan.key(),
                               "summary": summary, **(extra or {}),
                               "flexarm_version": __version__}, default=str))
        return
    console = _console()
    if not quiet:
        _print_summary(summary, console, title)
    fr = summary["fractions"]
    console.print(f"{summary['n_runs']} runs ({result.resumed_chunks} chunks found done, "
                  f"{result.computed_chunks} computed): completed {100 * fr['completed']:.1f} %, "
                  f"diverged {100 * fr['diverged']:.1f} %, failed {100 * fr['failed']:.1f} %, "
                  f"invalid {100 * fr['invalid']:.1f} %; task done "
                  f"{100 * summary.get('verdicts', {}).get('passed', 0.0):.1f} %; "
                  f"table {result.directory / 'runs.parquet'}", markup=False)


def _base(scenario: str, sets):
    from ..io.scenario import apply_overrides, load_scenario  # deferred: keeps --help fast

    s = load_scenario(scenario)
    return apply_overrides(s, sets) if sets else s


def register(app: typer.Typer) -> None:
    """Add the ``study``, ``sweep`` and ``mc`` commands to ``app``."""
    @app.command("study")
    def study(
        name: str = typer.Argument(..., help="environment (§6.2), payload (§6.3), motor "
                                   "(§6.4), payload-motor (§6.5) or observer (§6.6)."),
        output: Path | None = _OUT,
        workers: int | None = _WORKERS,
        scheduler: str | None = _SCHEDULER,
        duration: float | None = typer.Option(None, "--duration", help="Shorter runs \\[s] "
                                              "(> 4.5) for a quick look; the claims are "
                                              "about 10 s."),
        scenario: str | None = typer.Option(None, "--scenario", metavar="SCENARIO",
                                            help="The design the study starts from: a "
                                                 "shipped name or a .toml (e.g. a tuned "
                                                 "best.toml) \\[default paper-08]."),
        set_: list[str] | None = _SET,
        quiet: bool = _QUIET,
        as_json: bool = _JSON,
        verbose: bool = _VERBOSE,
    ):
        """Run one of the paper's robustness studies; print its claims beside our numbers."""
        with _errors(verbose):
            from ..figures.runs import save_figures  # deferred: keeps --help fast
            # deferred: keeps --help fast
            from ..studies.paper import PAPER_STUDIES, run_paper_study

            if name not in PAPER_STUDIES:
                raise ParameterError(f"study = {name!r}: unknown study; valid studies are "
                                     f"{', '.join(PAPER_STUDIES)}")
            sets = list(set_ or ())
            if output is not None:
                target = output
            elif sets or scenario is not None:  # another design: its own default directory
                import hashlib

                tag = hashlib.sha256(json.dumps([scenario, sets]).encode()).hexdigest()[:10]
                target = Path("flexarm-out") / f"study-{name}-{tag}"
            else:
                target = Path("flexarm-out") / f"study-{name}"
            directory = _output(target, create=False)
            if scheduler is None:  # compiled here (on Dask: in the workers)
                # deferred: keeps --help fast
                from ..io.scenario import apply_overrides, load_scenario
                from ..studies.paper import BASE_SCENARIO  # deferred: keeps --help fast

                design = apply_overrides(load_scenario(scenario or BASE_SCENARIO), sets)
                _compile_notice(design, verbose=verbose, quiet=quiet, batch=True)
            report = run_paper_study(name, workers=workers, scheduler=scheduler,
                                     progress=_progress(quiet, as_json), duration=duration,
                                     directory=directory, sets=sets, scenario=scenario)
            paths = save_figures(report.figures, directory)
            report.table.to_csv(directory / "runs-with-claims-measures.csv", index=False)
            if as_json:
                from dataclasses import asdict

                typer.echo(json.dumps({"study": name, "section": report.section,
                                       "claims": [asdict(c) for c in report.claims],
                                       "notes": report.notes, "directory": str(directory),
                                       "figures": [str(p) for p in paths]}))
                return
            console = _console()
            _print_claims(report, console)
            console.print(f"figures: {', '.join(str(p) for p in paths)}; table "
                          f"{directory / 'runs.parquet'}", markup=False)

    @app.command("sweep")
    def sweep(
        scenario: str = typer.Argument(..., help="Base scenario (shipped name or .toml file)."),
        grid: list[str] = typer.Option(..., "--grid", "-g", metavar="KEY=VALUES",
                                       help="An axis: key=v1,v2,… (TOML literals), relative "
                                            "-20%,0%,+20% or lin(a,b,n). Repeatable."),
        oat: bool = typer.Option(False, "--oat", help="One at a time (base run, then each "
                                 "axis alone) instead of the full grid."),
        set_: list[str] | None = _SET,
        output: Path | None = _OUT,
        workers: int | None = _WORKERS,
        scheduler: str | None = _SCHEDULER,
        chunk_size: int | None = _CHUNK,
        traces: bool = _TRACES,
        quiet: bool = _QUIET,
        as_json: bool = _JSON,
        verbose: bool = _VERBOSE,
    ):
        """Sweep scenario keys over a grid (or one at a time); one row per run."""
        with _errors(verbose):
            from ..studies.runner import run_plan  # deferred: keeps --help fast
            from ..studies.sweep import sweep_plan  # deferred: keeps --help fast

            base = _base(scenario, set_)
            plan = sweep_plan(base, list(grid), mode="oat" if oat else "grid",
                              chunk_size=chunk_size, traces=traces)
            directory = _output(output if output is not None
                                else Path("flexarm-out") / f"sweep-{plan.key()[:10]}", create=False)
            if scheduler is None:  # compiled here (on Dask: in the workers)
                _compile_notice(base, verbose=verbose, quiet=quiet, batch=True,
                                runs=len(plan.variants))
            result = run_plan(plan, directory=directory, workers=workers, scheduler=scheduler,
                              progress=_progress(quiet, as_json))
            _finish(result, result.summary(), as_json, quiet, f"sweep of {base.name} "
                    f"({'one at a time' if oat else 'grid'}, {len(plan.variants)} runs)")

    @app.command("mc")
    def mc(
        scenario: str = typer.Argument(..., help="Base scenario (shipped name or .toml file)."),
        dist: list[str] = typer.Option(..., "--dist", "-d", metavar="KEY=DIST",
                                       help="key=uniform(a,b), normal(mean,std), rel(p%) or "
                                            "relnormal(p%). Repeatable."),
        samples: int = typer.Option(100, "--samples", "-n", min=1, help="Number of samples."),
        seed: int = typer.Option(0, "--seed", min=0, help="Root seed (SeedSequence entropy)."),
        replay: int | None = typer.Option(None, "--replay", min=0, metavar="K",
                                          help="Run sample K alone (from the seed) and print "
                                               "its row; writes nothing."),
        set_: list[str] | None = _SET,
        output: Path | None = _OUT,
        workers: int | None = _WORKERS,
        scheduler: str | None = _SCHEDULER,
        chunk_size: int | None = _CHUNK,
        traces: bool = _TRACES,
        quiet: bool = _QUIET,
        as_json: bool = _JSON,
        verbose: bool = _VERBOSE,
    ):
        """Monte Carlo over parameter distributions, each sample seeded on its own."""
        with _errors(verbose):
            from ..studies.montecarlo import mc_plan, replay_sample  # deferred: keeps --help fast
            from ..studies.runner import run_plan  # deferred: keeps --help fast

            base = _base(scenario, set_)
            if replay is not None:
                row = replay_sample(base, list(dist), seed, replay, samples=samples)
                typer.echo(json.dumps({k: (v.item() if hasattr(v, "item") else v)
                                       for k, v in row.items()}, default=str))
                return
            plan = mc_plan(base, list(dist), samples=samples, seed=seed,
                           chunk_size=chunk_size, traces=traces)
            directory = _output(output if output is not None
                                else Path("flexarm-out") / f"mc-{plan.key()[:10]}", create=False)
            if scheduler is None:  # compiled here (on Dask: in the workers)
                _compile_notice(base, verbose=verbose, quiet=quiet, batch=True,
                                runs=len(plan.variants))
            result = run_plan(plan, directory=directory, workers=workers, scheduler=scheduler,
                              progress=_progress(quiet, as_json))
            _finish(result, result.summary(), as_json, quiet,
                    f"Monte Carlo of {base.name} ({samples} samples, seed {seed})",
                    extra={"seed": seed, "samples": samples})
