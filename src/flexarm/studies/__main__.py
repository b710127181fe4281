"""``python -m flexarm.studies``: the study commands alone (``study``, ``sweep``, ``mc``).

The same commands as ``flexarm study|sweep|mc`` once the main app registers them.
"""

import typer

from ..cli.studies import register

app = typer.Typer(name="flexarm-studies", add_completion=False, no_args_is_help=True,
                  pretty_exceptions_enable=False,
                  help="Robustness studies, sweeps and Monte Carlo of flexarm scenarios.")
register(app)

if __name__ == "__main__":
    app(prog_name="python -m flexarm.studies")
