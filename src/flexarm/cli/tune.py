"""``flexarm tune``: search a scenario's gains with Optuna's CMA-ES (flexarm.tuning)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from ._common import EXIT_BAD_INPUT, _QUIET, _SET, _VERBOSE, _console, _errors, _Exit, _load
from ._common import _compile_notice, _output, _quiet


def tune_(
    scenario: str = typer.Argument(..., help="A shipped scenario name or a .toml file."),
    param: list[str] | None = typer.Option(
        None, "--param", "-p", metavar="KEY=LOW:HIGH[:log|:int] | KEY=A,B",
        help="A searched scenario key, e.g. controller.k_s=0.01:10:log. Repeatable."),
    objective: str | None = typer.Option(
        None, "--objective", metavar="EXPR", help="Metrics, numbers, + - * / **, max/min/abs, "
        "e.g. 'e_p_deg+0.1*rmsv_V' (default e_p_deg + e_f_N/20); nominal_<metric> is the "
        "nominal run's."),
    dist: list[str] | None = typer.Option(
        None, "--dist", metavar="KEY=DIST", help="Robust over Monte Carlo samples of the true "
        "plant, as flexarm mc: plant.link.tip_mass=rel(50%). Repeatable."),
    robust_samples: int | None = typer.Option(None, "--robust-samples", min=0, metavar="N",
                                              help="Samples of --dist (seeded by --seed) "
                                                   "\\[default 16 with --dist]."),
    corners: str | None = typer.Option(
        None, "--corners", metavar="SET", help="Robust over the corners of the paper's studies: "
        "paper (§6.2–6.5), paper-claims (§6.3–6.5) or a list: payload,motor; a study's runs "
        "may be scaled: payload:0.7,motor:0.8 (objective ÷ scale)."),
    robust: str = typer.Option("worst", "--robust", help="Aggregate: worst, cvar90, mean."),
    max_saturation: float | None = typer.Option(
        None, "--max-saturation", metavar="S", min=0.0,
        help="Infeasible when a run is at ±u_sat longer than S seconds."),
    max_force_error: float | None = typer.Option(
        None, "--max-force-error", metavar="P", min=0.0,
        help="Infeasible when a run's final force is more than P % off F_d."),
    no_worse: list[str] | None = typer.Option(
        None, "--no-worse", metavar="METRIC[,METRIC…]", help="Infeasible when the nominal "
        "run's metric is larger than with the scenario's own gains (run in the same batch), "
        "e.g. e_p_deg,e_f_N,rmse,rmsv_V. Repeatable."),
    recipe: str | None = typer.Option(None, "--recipe", help="A shipped problem: paper-claims "
                                      "(its options are defaults; yours override them)."),
    trials: int = typer.Option(20, "--trials", "-n", min=1, help="Completed trials wanted "
                               "(a rerun resumes and only runs the missing ones)."),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the sampler and --dist."),
    workers: int = typer.Option(1, "--workers", "-w", min=1, max=64, help="Processes sharing "
                                "the study (one SQLite storage; each its own sampler seed)."),
    output: Path = typer.Option(..., "--output", "-o", metavar="DIR",
                                help="The study (tune.db) and its outputs."),
    set_: list[str] | None = _SET,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Tune a scenario's gains, optionally robust over perturbed plants (resumable)."""
    with _errors(verbose):
        try:
            import optuna  # noqa: F401
        except ImportError:
            raise _Exit(EXIT_BAD_INPUT, "flexarm tune needs Optuna and cmaes: pip install "
                        "'flexarm[tune]'") from None
        from ..jobs import tune as tune_job  # deferred: keeps --help fast

        quiet = _quiet(quiet)
        _output(output, create=False)  # made when the tuning starts: a refusal leaves none
        s = _load(scenario, set_)
        # flexarm.tune: the command is a layer over it (compiling said once the input is good)
        tuning = tune_job(s, list(param or ()), objective=objective, trials=trials,
                          dist=list(dist or ()), robust_samples=robust_samples,
                          corners=corners, robust=robust, no_worse=list(no_worse or ()),
                          max_saturation=max_saturation, max_force_error=max_force_error,
                          recipe=recipe, seed=seed, workers=workers, directory=output,
                          progress=not quiet, on_start=lambda _: _compile_notice(
                              s, verbose=verbose, quiet=quiet, batch=True))
        payload, written = tuning.summary, tuning.written
        if as_json:
            typer.echo(json.dumps(payload))
        else:
            con = _console()
            runs = payload["n_runs_per_trial"]
            con.print(f"{payload['n_trials']} trials ({payload['n_feasible']} feasible), "
                      f"{runs} runs each; objective {payload['objective']}"
                      + (f", {robust} over {runs - 1} perturbed plants" if runs > 1 else ""),
                      markup=False)
            con.print(f"scenario's own gains: {payload['baseline_value']!r}"
                      f"{'' if payload['baseline_feasible'] else ' (infeasible)'}", markup=False)
            con.print(f"best (trial {payload['best_trial']}): {payload['best_value']!r}"
                      f"{'' if payload['best_feasible'] else ' (infeasible)'}", markup=False)
            if not payload["best_feasible"] and payload["best_violations"]:
                con.print("  still violated: " + "; ".join(payload["best_violations"]),
                          markup=False)
            for k, v in payload["best_params"].items():
                con.print(f"  {k} = {v!r}   (was {payload['baseline_params'][k]!r})",
                          markup=False)
            if not quiet:
                con.print("wrote: " + ", ".join(map(str, written)), markup=False)

