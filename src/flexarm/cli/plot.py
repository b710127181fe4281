"""Command ``plot``: the figures of a saved run (``.nc``) or of a study directory."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import _VERBOSE, _errors, _output, _quiet

_QUIET = typer.Option(False, "--quiet", "-q", help="Do not list the files written.")


def plot_(
    file: Path = typer.Argument(..., metavar="FILE", help="A result file (flexarm run -o "
                                "x.nc) or a study directory (flexarm sweep, mc or study -o DIR)."),
    output: Path = typer.Option(..., "--output", "-o", metavar="DIR",
                                help="Directory for the PNG files (created if needed)."),
    metric: list[str] | None = typer.Option(
        None, "--metric", "-m", metavar="NAME",
        help="Study metric to draw (a column of runs.parquet, e.g. e_f_N). Repeatable; "
             "default e_p_deg, e_f_N, rmsv_V, force_error_final_pct."),
    dpi: int = typer.Option(120, "--dpi", min=30, max=600, help="Resolution of the PNGs."),
    quiet: bool = _QUIET,
    verbose: bool = _VERBOSE,
):
    """Draw a saved run (Figs. 7–9) or a study: sweep heatmap or line, Monte Carlo histograms
    and empirical CDFs, the paper figure of a study with traces; failed runs marked."""
    with _errors(verbose):
        from ..figures.runs import save_figures  # deferred: keeps --help fast
        from ..saved_figures import figures_of  # deferred: keeps --help fast

        _output(output, create=False)  # the one -o check, before any work
        figures = figures_of(file, metric)
        paths = save_figures(figures, output, dpi=dpi)
        if not _quiet(quiet):
            for p in paths:
                typer.echo(str(p))
