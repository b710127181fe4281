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
