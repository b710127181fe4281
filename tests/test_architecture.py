"""The package's layers hold (docs/architecture.md): import-linter's contracts in
``pyproject.toml`` — the layers top to bottom, and no cycle between sibling modules or
packages at any depth — kept, with no import ignored, and every part of the package in a
layer (a new module cannot sit outside the order)."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "flexarm"


def _config() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]


def _layer_names(contract: dict) -> set[str]:
    return {name.strip() for layer in contract["layers"] for name in layer.split("|")}


def test_the_contracts_are_the_layers_and_no_cycles_with_nothing_ignored():
    contracts = {c["type"]: c for c in _config()["contracts"]}
    assert set(contracts) == {"layers", "acyclic_siblings"}
    assert contracts["acyclic_siblings"]["ancestors"] == ["flexarm"]
    for c in contracts.values():
        assert not c.get("ignore_imports") and not c.get("ignored_imports"), c["name"]
        assert not c.get("exhaustive_ignores") and not c.get("unmatched_ignore_imports_alerting")


def test_every_module_and_package_has_a_layer():
    layers = _layer_names(next(c for c in _config()["contracts"] if c["type"] == "layers"))
    parts = {f"flexarm.{p.stem}" for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    parts |= {f"flexarm.{p.name}" for p in PACKAGE.iterdir()
              if p.is_dir() and (p / "__init__.py").exists()}
    assert parts - layers == set(), "give these a layer in pyproject.toml"
    assert layers - parts == set(), "these layers name nothing"


def test_lint_imports_keeps_every_contract():
    """As CI runs it: the installed ``lint-imports`` on the installed package."""
    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.exists():  # pragma: no cover - the test extra installs it
        pytest.fail("lint-imports is not installed: pip install -e '.[test]'")
    r = subprocess.run([str(exe), "--no-cache"], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "0 broken" in r.stdout
