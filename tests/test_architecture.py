"""The package's layers hold (docs/architecture.md): import-linter's contracts in
``pyproject.toml`` — the layers top to bottom, and no cycle between sibling modules or
packages at any depth — kept, with no import ignored, and every part of the package in a
layer (a new module cannot sit outside the order); and flexarm's own modules imported at
the top of a module unless deferring one keeps a heavy dependency away, which it says."""

from __future__ import annotations

import ast
import re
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


# ------------------------------------------------------------ imports inside functions
# The rule (docs/architecture.md, "Layers"): flexarm's own modules are imported at the top
# of a module. One is imported inside a function only to keep a heavy dependency off the
# import path of a module that does not otherwise load it (numba and the compiled engine,
# scipy's solvers, pydantic's models, numpy, matplotlib, pandas, xarray, optuna, Dask,
# Gymnasium; in the command line, anything that would slow ``flexarm --help``), and then it
# says so on its line or the line above: ``# deferred: <reason>``, one of REASONS.
REASONS = frozenset({"numba", "scipy", "pydantic", "numpy", "matplotlib", "pandas", "xarray",
                     "optuna", "dask", "gymnasium", "stable-baselines3", "keeps --help fast"})
_DEFERRED = re.compile(r"#\s*deferred:\s*(.*?)\s*$")

#: Paths not yet reviewed against the rule (skipped). Empty since the engine's files were
#: reviewed; it must stay empty: never add one.
NOT_YET_REVIEWED: tuple[str, ...] = ()


def _module_name(path: Path, root: Path) -> tuple[str, bool]:
    """(dotted name, is a package's ``__init__``) of a file of the package at ``root``."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _targets(node: ast.Import | ast.ImportFrom, module: str, is_package: bool,
             root: Path) -> set[str]:
    """The flexarm modules an import statement loads (``from . import x``: the submodule x);
    empty for any other package's."""
    if isinstance(node, ast.Import):
        return {a.name for a in node.names if a.name.split(".")[0] == "flexarm"}
    if node.level:
        package = module.split(".") if is_package else module.split(".")[:-1]
        package = package[: len(package) - (node.level - 1)]
        base = ".".join(package + ([node.module] if node.module else []))
    else:
        base = node.module or ""
    if base.split(".")[0] != "flexarm":
        return set()
    out = set()
    for a in node.names:
        sub = root.parent.joinpath(*f"{base}.{a.name}".split("."))
        is_module = sub.with_suffix(".py").exists() or (sub / "__init__.py").exists()
        out.add(f"{base}.{a.name}" if is_module else base)
    return out


def _imports(tree: ast.Module):
    """(node, inside a function) for every import statement; those under ``if
    TYPE_CHECKING:`` are left out (they never run)."""
    def walk(node, in_function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child, in_function
            yield from walk(child, in_function or isinstance(
                child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))
    yield from walk(tree, False)


def _reason(lines: list[str], node) -> str | None:
    """The ``# deferred:`` reason on the statement's lines or on the comment line above."""
    for text in lines[node.lineno - 1:node.end_lineno]:
        if m := _DEFERRED.search(text):
            return m.group(1)
    above = lines[node.lineno - 2].strip() if node.lineno > 1 else ""
    if above.startswith("#") and (m := _DEFERRED.search(above)):
        return m.group(1)
    return None


def deferred_import_problems(root: Path = PACKAGE) -> list[str]:
    """``file:line: import — what is wrong`` for each in-function import of a flexarm module
    that breaks the rule (paths of NOT_YET_REVIEWED skipped)."""
    problems = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith(NOT_YET_REVIEWED):
            continue
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()
        module, is_package = _module_name(path, root)
        found = [(node, inner, _targets(node, module, is_package, root))
                 for node, inner in _imports(ast.parse(text, filename=str(path)))]
        at_top = set().union(*(t for _, inner, t in found if not inner))
        for node, inner, targets in found:
            if not inner or not targets:
                continue
            where = f"src/flexarm/{rel}:{node.lineno}: {ast.unparse(node)}"
            if already := sorted(targets & at_top):
                problems.append(f"{where} — {', '.join(already)} is imported at the top of "
                                "the file already: use that import")
                continue
            why = _reason(lines, node)
            if why is None:
                problems.append(f"{where} — imported inside a function without a reason: "
                                "move it to the top, or say '# deferred: <reason>'")
            elif why not in REASONS:
                problems.append(f"{where} — '# deferred: {why}': the reason is one of "
                                f"{', '.join(sorted(REASONS))}")
    return problems


def test_flexarm_imports_are_at_the_top_unless_deferred_for_a_reason():
    problems = deferred_import_problems()
    assert not problems, "\n".join(problems)


def test_the_not_yet_reviewed_paths_exist():
    """A path renamed or removed leaves the list (which only shrinks)."""
    missing = [p for p in NOT_YET_REVIEWED if not (PACKAGE / p).exists()]
    assert not missing, f"remove from NOT_YET_REVIEWED: {missing}"


def test_the_deferred_import_check_finds_each_kind_of_problem(tmp_path):
    """The check fails on an import without a reason, with a reason not in the list, or of
    a module the file imports at its top already; a reasoned one passes."""
    pkg = tmp_path / "flexarm"
    (pkg / "io").mkdir(parents=True)
    for name in ("__init__.py", "errors.py", "io/__init__.py", "io/scenario.py"):
        (pkg / name).write_text("")
    (pkg / "io" / "results.py").write_text(
        "from ..errors import ParameterError\n"
        "\n\n"
        "def a():\n"
        "    from .scenario import load_scenario\n"
        "\n\n"
        "def b():\n"
        "    from .scenario import load_scenario  # deferred: numba\n"
        "    # deferred: keeps --help fast\n"
        "    from . import scenario\n"
        "\n\n"
        "def c():\n"
        "    from .scenario import load_scenario  # deferred: it is big\n"
        "    from ..errors import SimulationError  # deferred: numba\n"
        "    import flexarm.io.scenario\n"
        "    import numpy\n")
    problems = deferred_import_problems(pkg)
    assert [p.split(": ", 1)[0] for p in problems] == [
        "src/flexarm/io/results.py:5", "src/flexarm/io/results.py:15",
        "src/flexarm/io/results.py:16", "src/flexarm/io/results.py:17"], problems
    assert "without a reason" in problems[0] and "the reason is one of" in problems[1]
    assert "imported at the top of the file already" in problems[2]
    assert "without a reason" in problems[3]
