"""A synthetic experiment: the paper's arm with other numbers (the truth), excited by
``flexarm excite``'s default PRBS (contact included), logged by the scenario's sensors."""

from __future__ import annotations

import pytest

from flexarm.identification import excite
from flexarm.io.scenario import scenario_of

#: the truth as factors on the paper's values
TRUTH = {"plant.motor.inertia": 1.15, "plant.motor.viscous_friction": 0.9,
         "plant.friction.coulomb_torque": 1.2, "plant.link.stiffness": 0.85,
         "plant.link.tip_mass": 1.1, "plant.environment.stiffness": 1.25}
BASE = scenario_of("paper-08")


def value(s, key):
    node = s
    for part in key.split("."):
        node = getattr(node, part)
    return node


def truth_scenario(**extra):
    return scenario_of(BASE, {**{k: value(BASE, k) * f for k, f in TRUTH.items()}, **extra})


@pytest.fixture(scope="session")
def noise_free():
    """A 10-s, 1-kHz experiment on the truth plant, ideal sensors."""
    return excite(truth_scenario(), "prbs", amplitude=3.0, offset=1.0, period=0.2, seed=3)
