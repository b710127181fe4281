"""``sim.log_every``: the trace keeps every k-th sample, bit for bit the full trace's rows
0, k, 2k, …; the metrics stay computed from every sample (online); the memory pre-flight
counts the kept samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario, scenario_metrics
from flexarm.params import SimSettings
from flexarm.sim.cost import check_log_memory


@pytest.fixture(scope="module")
def base():
    return apply_overrides(load_scenario("paper-08"), ["sim.duration=5.0"])


def _same_rows(full, dec, k):
    assert dec.status == full.status
    for name in (*full.signals, *full.internals):
        want = np.asarray(full[name])[::k]
        np.testing.assert_array_equal(np.asarray(dec[name]), want, err_msg=name)


@pytest.mark.parametrize("method", ["compiled", "python"])
def test_trace_is_every_kth_row_and_metrics_are_identical(base, method):
    full = run_scenario(base, method=method)
    k = 7  # 5000 samples: the last one is not a multiple of k
    s = apply_overrides(base, [f"sim.log_every={k}"])
    dec = run_scenario(s, method=method)
    assert dec.t.size == 5000 // k + 1 < full.t.size
    _same_rows(full, dec, k)
    np.testing.assert_array_equal(dec.kernel_metrics, full.kernel_metrics)
    assert [(e.time, e.kind) for e in dec.events] == [(e.time, e.kind) for e in full.events]
    m_full, m_dec = scenario_metrics(base, full), scenario_metrics(s, dec)
    for key, value in m_full.to_dict().items():
        assert m_dec.to_dict()[key] == value, key
    # with t_c = "contact" too: the kernel's windows, over every sample
    sc = apply_overrides(s, ["metrics.t_c=contact"])
    fc = apply_overrides(base, ["metrics.t_c=contact"])
    assert scenario_metrics(sc, run_scenario(sc, method=method)) == scenario_metrics(
        fc, run_scenario(fc, method=method))


def test_other_windows_on_a_decimated_trace_are_refused(base):
    s = apply_overrides(base, ["sim.log_every=10"])
    r = run_scenario(s)
    from flexarm.analysis.metrics import paper_metrics

    with pytest.raises(ParameterError, match="log_every = 10"):
        paper_metrics(r, t_c=2.0, t_p=3.5)


def test_diverged_run_keeps_the_kept_rows_up_to_the_last_good_sample(base):
    s = apply_overrides(base, ["sim.divergence_angle=0.3"])  # diverges on the way to 30°
    full = run_scenario(s)
    assert full.status == "diverged"
    for k in (3, 4):
        dec = run_scenario(apply_overrides(s, [f"sim.log_every={k}"]))
        _same_rows(full, dec, k)


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "x"])
def test_log_every_must_be_an_integer_at_least_one(base, bad):
    value = bad if not isinstance(bad, str) else f'"{bad}"'
    if isinstance(bad, bool):
        value = "true"
    with pytest.raises(ParameterError, match=r"sim\.log_every"):
        apply_overrides(base, [f"sim.log_every={value}"])


def test_memory_preflight_counts_the_kept_samples(base, monkeypatch):
    monkeypatch.setenv("FLEXARM_MAX_LOG_BYTES", str(2**30))  # 1 GiB, on any machine
    long = SimSettings(duration=100000.0)
    with pytest.raises(ParameterError, match=r"raise sim\.log_every") as exc:
        check_log_memory(long, base.controller)
    # the stride it names is enough, one less is not (or is the stride 1 refused above)
    need = int(str(exc.value).split("≥ ")[1].split(" ")[0])
    assert check_log_memory(long.model_copy(update={"log_every": need}), base.controller) \
        <= 2**30
    if need > 2:
        with pytest.raises(ParameterError):
            check_log_memory(long.model_copy(update={"log_every": need - 1}), base.controller)
    assert check_log_memory(long.model_copy(update={"log_every": 1000}), base.controller) \
        < 2**30
    # run_scenario refuses before anything is allocated, and passes the pre-flight with k
    s = apply_overrides(base, ["sim.duration=100000"])
    with pytest.raises(ParameterError, match="memory limit"):
        run_scenario(s)
    assert math.isfinite(check_log_memory(
        apply_overrides(s, ["sim.log_every=1000"]).sim, s.controller))
