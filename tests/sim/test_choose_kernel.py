"""Which batch kernel a batch runs on (``simulate_batch(kernel="auto")``): the per-variant
kernel unless the lockstep kernel is cached or the batch repays compiling it."""

import numpy as np
import pytest

from flexarm.io.scenario import load_scenario
from flexarm.sim import batch


@pytest.fixture
def s():
    return load_scenario("paper-08")


@pytest.mark.parametrize("cached, n, duration, expected", [
    (False, 8, 10.0, "reference"),  # a cold cache, a small study: no 45-s compile
    (False, 10_000, 10.0, "lockstep"),  # 1e5 s of simulated time: worth it
    (False, 9_999, 10.0, "reference"),
    (True, 2, 10.0, "lockstep"),  # compiled already: the faster one
    (True, 1, 10.0, "reference"),  # one run: the single run's loop
])
def test_choice(monkeypatch, s, cached, n, duration, expected):
    monkeypatch.setattr(batch, "compiled_or_cached", lambda entry: cached)
    assert batch.choose_kernel(n, duration, s.plant, s.controller) == expected


def test_auto_runs_the_chosen_kernel_with_the_same_numbers(monkeypatch, s):
    """``auto`` passes its choice to run_prepared; either kernel, the same bits."""
    chosen = []
    real = batch.run_prepared
    monkeypatch.setattr(batch, "run_prepared",
                        lambda args, **kw: chosen.append(kw["kernel"]) or real(args, **kw))
    monkeypatch.setattr(batch, "compiled_or_cached", lambda entry: False)
    short = s.sim.model_copy(update={"duration": 0.5})
    auto = batch.simulate_batch([s.plant] * 3, s.controller, short,
                                metric_windows=(0.2, 0.3))
    ref = batch.simulate_batch([s.plant] * 3, s.controller, short, kernel="reference",
                               metric_windows=(0.2, 0.3))
    assert chosen == ["reference", "reference"]
    np.testing.assert_array_equal(auto.final_state, ref.final_state)


def test_run_prepared_refuses_auto(s):
    from flexarm.errors import ParameterError

    prepared = batch.prepare_batch([s.plant], s.controller, s.sim)
    with pytest.raises(ParameterError, match="kernel = 'auto'"):
        batch.run_prepared(prepared, kernel="auto")
