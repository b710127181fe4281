"""``flexarm list`` and ``flexarm versions``."""

from __future__ import annotations

import json

import typer

from ._common import (
    _VERBOSE,
    _errors,
)


def _studies() -> tuple[list[tuple[str, str]], str | None]:
    """[(name, description)] of the paper's robustness studies, or ([], why not available)."""
    try:
        from ..studies.paper import PAPER_STUDIES  # deferred: keeps --help fast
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


def list_(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    verbose: bool = _VERBOSE,
):
    """List the shipped scenarios and the paper's robustness studies."""
    with _errors(verbose):
        from ..io.scenario import list_scenarios, load_scenario  # deferred: keeps --help fast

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


def versions_(
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    verbose: bool = _VERBOSE,
):
    """Print the environment: Python, platform, flexarm and its dependencies."""
    with _errors(verbose):
        from ..io.results import versions  # deferred: keeps --help fast

        v = versions()
        if as_json:
            typer.echo(json.dumps(v))
            return
        width = max(map(len, v))
        for key, value in v.items():
            typer.echo(f"{key:<{width}}  {value}")
