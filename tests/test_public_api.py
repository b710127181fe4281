"""The public API: every name the README uses is importable from ``flexarm``."""

import flexarm


def test_every_public_name_resolves():
    for name in flexarm.__all__:
        assert getattr(flexarm, name) is not None, name


def test_readme_first_simulation_runs():
    from flexarm import APIDSMC, SimSettings, plant_preset, simulate

    plant = plant_preset("paper", contact_ratio=0.8)
    result = simulate(plant, APIDSMC(nominal=plant), SimSettings(duration=3.5))
    assert result.status == flexarm.Status.COMPLETED
    assert result.contact_time < 3.5


def test_all_extra_names_every_optional_feature():
    """``pip install 'flexarm[all]'`` installs every extra but the test environment."""
    import re
    import tomllib
    from importlib.metadata import metadata
    from pathlib import Path

    extras = set(metadata("flexarm").get_all("Provides-Extra") or [])
    assert "all" in extras
    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    if not pyproject.is_file():  # pragma: no cover - installed without its source tree
        return
    optional = tomllib.loads(pyproject.read_text())["project"]["optional-dependencies"]
    (spec,) = optional["all"]
    named = set(re.fullmatch(r"flexarm\[(.*)\]", spec).group(1).split(","))
    assert named == set(optional) - {"all", "test", "docs"}  # environments, not features


def test_the_package_is_typed():
    from importlib.resources import files

    assert files("flexarm").joinpath("py.typed").is_file()


def test_readme_python_jobs_run_as_written(tmp_path):
    """The README's block of Python jobs, as a user pastes it (a fresh interpreter)."""
    import subprocess
    import sys
    from pathlib import Path

    readme = Path(__file__).resolve().parents[1] / "README.md"
    text = readme.read_text(encoding="utf-8")
    start = text.index("The command line's jobs are Python functions too")
    block = text[text.index("```python\n", start) + len("```python\n"):]
    block = block[:block.index("```")]
    assert "flexarm.monte_carlo(" in block and "flexarm.stability(" in block
    out = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    e_p, passed = out.stdout.split()[:2]
    assert float(e_p) > 0 and passed in ("True", "False")
