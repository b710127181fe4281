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
