"""Shared pieces of the study tests: a short paper scenario (t_f = 5 s) keeps them fast."""

from __future__ import annotations

import pytest

from flexarm.io.scenario import apply_overrides, load_scenario

SHORT = 5.0  # s: the shortest run whose force window [t_p = 4.5 s, t_f] is not empty


@pytest.fixture(scope="session")
def short_base():
    return apply_overrides(load_scenario("paper-08"), [f"sim.duration={SHORT}"])
