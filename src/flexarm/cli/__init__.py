"""``flexarm``: a thin command line over scenarios, the engine, metrics, result files, the report.

Commands: ``run``, ``show``, ``validate``, ``list``, ``table3``, ``stability``, ``replay``,
``report``, ``versions``, ``compare``, ``tune``, ``plot`` (and ``study``, ``sweep``,
``mc``), and the option ``--version``.

Exit codes: 0 success; 1 a simulation that did not complete (diverged/failed), a replay
that did not match, or an unexpected error; 2 bad input (a parameter out of range, an
unknown scenario, a bad ``--set``, a malformed or missing file, an output that cannot be
written; also typer's own usage errors). Errors are one line on stderr; ``-v`` shows the
traceback. ``-q`` silences progress and informational lines (results still print).

One module per command group (:mod:`.run`, :mod:`.info`, :mod:`.paper`, :mod:`.stability`,
:mod:`.studies`, :mod:`.plot`, ...); shared pieces in :mod:`._common`. Heavy modules (numba,
the engine, matplotlib, xarray) are imported inside the commands, so ``flexarm --version``
stays fast (tests/cli check that ``import flexarm.cli`` imports none of them). The -v/-q flags
live on the click context (no module-level state).
"""

from __future__ import annotations

import typer

from .. import __version__
from . import compare, identify, info, paper, plot, run, stability, studies, tune
from ._common import _QUIET, _VERBOSE

app = typer.Typer(
    name="flexarm",
    help="Simulate a flexible arm in contact with its environment (APIDSMC + DO).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


def _version_callback(value: bool):
    if value:
        typer.echo(f"flexarm {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    ctx: typer.Context,
    version: bool = typer.Option(False, "--version", callback=_version_callback, is_eager=True,
                                 help="Print the version and exit."),
    verbose: bool = _VERBOSE,
    quiet: bool = _QUIET,
):
    """Simulate a single-link flexible arm touching its environment at an unknown point."""
    ctx.obj = {"verbose": verbose, "quiet": quiet}


for _name, _command in (("run", run.run), ("show", run.show), ("validate", run.validate),
                        ("list", info.list_), ("table3", paper.table3),
                        ("stability", stability.stability_), ("replay", run.replay_),
                        ("report", paper.report_), ("versions", info.versions_),
                        ("compare", compare.compare_), ("tune", tune.tune_),
                        ("plot", plot.plot_), ("identify", identify.identify_),
                        ("excite", identify.excite_)):
    app.command(_name)(_command)
studies.register(app)
