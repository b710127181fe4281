"""The batch kernel (many variants, metrics accumulated in-kernel) equals single runs.

Every metric of every variant agrees with :func:`flexarm.analysis.metrics.paper_metrics`
on the full trace of a single run to 1e-9 relative, including a diverging variant and
perturbed plants with the nominal controller; the parallel and the serial batch kernels
(the Dask path) agree bit for bit, whatever the thread count.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np
import pytest

from flexarm.io.perturber import perturb
from flexarm.io.scenario import run_scenario, scenario_metrics
from flexarm.sim.batch import METRIC_NAMES, simulate_batch

OVERRIDES = [
    [],
    ["controller.observer=false"],
    ["plant.link.tip_mass=1.2522"],                    # m −50 %, controller nominal
    ["plant.motor.viscous_friction=0.0477"],           # v −20 %: a limit cycle, saturates
    ["plant.environment.stiffness=5157.0", "controller.desired_force=15.0"],
    ["sim.divergence_angle=0.2"],                      # declared diverged at |θ| > 0.2 rad
]


def _close(a: float, b: float, rel: float = 1e-9) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-300) or a == b


@pytest.fixture(scope="module")
def scenarios(short_base):
    return [perturb(short_base, o) if o else short_base for o in OVERRIDES]


def _batch(scenarios, **kw):
    # the divergence bound is a sim setting: batch each settings group separately
    out = {}
    for i, s in enumerate(scenarios):
        out.setdefault(s.sim, []).append(i)
    rows = [None] * len(scenarios)
    for sim, idx in out.items():
        b = simulate_batch([scenarios[i].plant for i in idx],
                           [scenarios[i].controller for i in idx], sim, **kw)
        for j, i in enumerate(idx):
            rows[i] = b.row(j)
    return rows


def test_batch_metrics_equal_single_runs(scenarios):
    rows = _batch(scenarios)
    statuses = set()
    for s, row in zip(scenarios, rows, strict=True):
        single = asdict(scenario_metrics(s, run_scenario(s)))
        assert row["status"] == single["status"]
        statuses.add(row["status"])
        for k in METRIC_NAMES:
            assert _close(float(row[k]), float(single[k])), (s.name, k, row[k], single[k])
    assert statuses == {"completed", "diverged"}  # both outcomes are covered


def test_parallel_serial_and_thread_counts_agree_bit_for_bit(scenarios):
    ref = _batch(scenarios)
    for kw in ({"parallel": False}, {"threads": 1}):
        other = _batch(scenarios, **kw)
        for a, b in zip(ref, other, strict=True):
            assert a.keys() == b.keys()
            for k in a:
                va, vb = a[k], b[k]
                assert (va == vb) or (isinstance(va, float) and np.isnan(va) and np.isnan(vb))


def test_bad_thread_count_is_named(scenarios):
    from flexarm.errors import ParameterError

    with pytest.raises(ParameterError, match="threads = 0"):
        simulate_batch([scenarios[0].plant], scenarios[0].controller, scenarios[0].sim,
                       threads=0)


def test_mixed_link_models_in_one_batch_are_refused_with_a_clear_error():
    from flexarm.control.apidsmc import APIDSMC
    from flexarm.errors import ParameterError
    from flexarm.params import SimSettings, plant_preset
    from flexarm.sim.batch import simulate_batch

    lumped = plant_preset("paper", contact_ratio=0.8)
    beam = plant_preset("paper", contact_ratio=0.8, link_model="beam")
    with pytest.raises(ParameterError, match=r"share the link model.*'beam', 3.*'lumped', 0"):
        simulate_batch([lumped, beam], APIDSMC(nominal=lumped), SimSettings(duration=0.01))
