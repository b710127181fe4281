"""``python -m flexarm``: the same command line as the ``flexarm`` console script."""

from .cli import app

app(prog_name="flexarm")
