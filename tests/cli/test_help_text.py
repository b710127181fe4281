"""Every command's ``--help`` shows the bracketed text of its help strings literally
(rich markup would eat ``[s]``, ``[default 32]``, ``flexarm[dask]`` as unknown tags)."""

from __future__ import annotations

import re

import pytest
import typer
from typer.testing import CliRunner

from flexarm.cli import app

BRACKETED = re.compile(r"\w*\[[^\[\]\s][^\[\]]*\]")


def _commands():
    root = typer.main.get_command(app)
    return [(name, cmd) for name, cmd in sorted(root.commands.items())]


def _help_texts(cmd) -> list[str]:
    texts = [cmd.help or ""]
    texts += [getattr(p, "help", None) or "" for p in cmd.params]
    return [t.replace("\\[", "[") for t in texts]  # an escaped bracket is shown as "["


def _flat(text: str) -> str:
    return " ".join(re.sub(r"[│╭╮╰╯─]", " ", text).split())


@pytest.mark.parametrize("name", [n for n, _ in _commands()])
def test_bracketed_help_text_is_shown_literally(name):
    cmd = dict(_commands())[name]
    result = CliRunner().invoke(app, [name, "--help"], env={"COLUMNS": "400"})
    assert result.exit_code == 0, result.output
    shown = _flat(result.output)
    for text in _help_texts(cmd):
        for bracket in BRACKETED.findall(" ".join(text.split())):
            assert bracket in shown, f"flexarm {name} --help lost {bracket!r}"


def test_the_known_brackets_are_there():
    shown = {n: _flat(CliRunner().invoke(app, [n, "--help"], env={"COLUMNS": "400"}).output)
             for n in ("sweep", "study", "stability")}
    assert "[default: about two seconds of compute" in shown["sweep"]
    assert "flexarm[dask]" in shown["sweep"]
    assert "Shorter runs [s]" in shown["study"]
    assert "sups [s]" in shown["stability"]
