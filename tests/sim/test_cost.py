"""Bounded cost, said before it is paid: a sub-step cap naming the stiff parameter, a memory
pre-flight of long runs, and sweep grids checked before anything is allocated."""

from __future__ import annotations

import re

import pytest

from flexarm.errors import ParameterError
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario
from flexarm.sim.cost import MAX_AUTO_SUBSTEPS, check_log_memory, log_bytes
from flexarm.studies.sweep import MAX_RUNS, sweep_plan

BASE = load_scenario("paper-08")


@pytest.mark.parametrize("key, value, needed", [
    # before: 4.4e9, 1.4e6 and 1e16 sub-steps per sample, a run that never ends
    ("plant.link.stiffness", "1e12", 4.44e9),
    ("plant.environment.contact_ratio", "0.9999", 1.39e6),
    ("plant.environment.contact_ratio", "1e-6", 1.05e16),
])
def test_a_too_stiff_model_is_refused_naming_the_parameter_and_the_count(key, value, needed):
    s = apply_overrides(BASE, [f"{key}={value}"])
    with pytest.raises(ParameterError) as info:
        run_scenario(s)
    msg = str(info.value)
    assert f"the stiffness comes from {key} = {float(value):.6g}" in msg
    assert f"more than the cap {MAX_AUTO_SUBSTEPS}" in msg
    count = float(re.search(r"needs ([0-9.e+]+) RK4 sub-steps", msg).group(1))
    assert count == pytest.approx(needed, rel=0.02)


def test_a_stiff_but_affordable_model_still_runs():
    # the plant alone stiff (the controller's model the paper's: a nominal this stiff is
    # refused, tests/cli/test_rough_edges.py)
    s = apply_overrides(BASE, ["sim.duration=5.0", "plant.link.stiffness=1e6",
                               f"nominal.link.stiffness={BASE.plant.link.stiffness!r}"])
    res = run_scenario(s)
    assert 1000 < res.substeps <= MAX_AUTO_SUBSTEPS   # stiff but affordable: it runs
    assert res.status == "completed"


def test_a_long_run_is_refused_before_its_log_is_allocated(monkeypatch):
    monkeypatch.setenv("FLEXARM_MAX_LOG_BYTES", str(8 * 2**30))
    s = apply_overrides(BASE, ["sim.duration=100000"])
    assert log_bytes(s.sim, s.controller) > 8 * 2**30          # 26 GiB of float64 log
    with pytest.raises(ParameterError, match=r"sim\.duration = 100000 s .* GiB, more than "
                                             r"the memory limit 8 GiB"):
        run_scenario(s)
    assert check_log_memory(BASE.sim, BASE.controller) == log_bytes(BASE.sim, BASE.controller)


def test_the_memory_estimate_is_the_size_of_the_log():
    s = apply_overrides(BASE, ["sim.duration=5.0"])
    r = run_scenario(s)
    logged = sum(a.nbytes for a in (*r.signals.values(), *r.internals.values()))
    assert log_bytes(s.sim, s.controller) == logged


def test_a_huge_sweep_grid_is_refused_before_allocation():
    with pytest.raises(ParameterError, match=r"the grid has 1e\+10 runs \(100000 × 100000\), "
                                             f"more than the limit of {MAX_RUNS} runs"):
        sweep_plan(BASE, ["plant.link.tip_mass=lin(0.1,1,100000)",
                          "plant.motor.inertia=lin(0.1,1,100000)"])


def test_a_stiff_study_variant_is_an_invalid_row_not_a_dead_study():
    from flexarm.studies.runner import Variant, run_chunk

    short = apply_overrides(BASE, ["sim.duration=5.0"])
    df, _ = run_chunk(short, [Variant(overrides=()),
                              Variant(overrides=("plant.link.stiffness=1e12",))], 0)
    assert list(df["status"]) == ["completed", "invalid"]
    assert "plant.link.stiffness = 1e+12" in df["message"][1]
