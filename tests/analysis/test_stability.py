"""§4 conditions and bounds (eqs. 48–53): closed forms, the disturbance read from a run, CLI."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from flexarm.analysis.stability import (
    disturbance_from_model,
    disturbance_from_observer,
    lumped_disturbance,
    paper_bounds,
    scenario_stability,
    stability_figure,
    stability_report,
)
from flexarm.errors import ParameterError
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario

SHORT = ["sim.duration=5.0", "metrics.t_p=4.0"]  # contact at ≈ 3 s, window 4–5 s


# ---------------------------------------------------------------- closed forms
def test_bounds_closed_form():
    # k_s = 1, ∂p/∂σ = 3, μ = 4: γ = 4/√4 = 2; σ bound = (2 + √(4 + 4·1·4·2))/2 = (2 + 6)/2 = 4
    gamma, sb = paper_bounds(1.0, 3.0, 4.0)
    assert gamma == pytest.approx(2.0, rel=1e-15)
    assert sb == pytest.approx(4.0, rel=1e-15)
    # k_s = 0.1, ∂p/∂σ = 4.5 (Table II), μ = 7: γ = 7/√7 = √7
    gamma, sb = paper_bounds(0.1, 4.5, 7.0)
    assert gamma == pytest.approx(math.sqrt(7.0))
    assert sb == pytest.approx((gamma + math.sqrt(gamma**2 + 0.4 * 7.0 * gamma)) / 0.2)


def test_bounds_undefined_and_bad_input():
    gamma, sb = paper_bounds(1.0, 1.0, 4.0)  # ∂p/∂σ − 1 = 0: (52) has no value
    assert math.isnan(gamma) and math.isnan(sb)
    assert math.isnan(paper_bounds(0.0, 3.0, 4.0)[1])  # k_s = 0: (53) has no value
    with pytest.raises(ParameterError, match="mu"):
        paper_bounds(1.0, 3.0, -1.0)


class _Result(SimpleNamespace):
    """A stand-in for SimulationResult: attributes plus ``result[name]`` from ``logs``."""

    def __getitem__(self, name):
        return self.logs[name]


def _synthetic(e_of_t, *, T=1e-3, n=4001, p=4.5):
    """A result whose ê follows the discrete observer ê_{k+1} = ê_k + T p (e_k − ê_k)."""
    t = np.arange(n) * T
    e = e_of_t(t)
    eh = np.zeros(n)
    for k in range(n - 1):
        eh[k + 1] = eh[k] + T * p * (e[k] - eh[k])
    ctrl = SimpleNamespace(observer=True, observer_gain=p, k_s=0.1)
    r = _Result(controller=ctrl, settings=SimpleNamespace(sample_time=T), t=t,
                status="completed", logs={"e_hat": eh, "sigma": np.zeros(n)})
    return r, e


def test_disturbance_recovered_from_observer_and_mu():
    """e(t) = 2 sin(3t): the observer identity returns e exactly; μ = max|ė| → 6."""
    r, e = _synthetic(lambda t: 2.0 * np.sin(3.0 * t))
    np.testing.assert_allclose(disturbance_from_observer(r), e[:-1], rtol=0, atol=1e-9)
    rep, tr = stability_report(r, t_start=0.0)
    assert rep.mu == pytest.approx(6.0, rel=1e-4)
    # ẽ of a first-order observer on 2 sin 3t settles to 2·3/√(p² + 9) in amplitude
    assert np.max(np.abs(tr["e_tilde"][tr["t"] > 2.0])) == pytest.approx(
        6.0 / math.hypot(4.5, 3.0), rel=2e-3)
    gamma = 6.0 / math.sqrt(2 * 3.5)
    assert rep.gamma == pytest.approx(gamma, rel=1e-4)
    assert rep.e_tilde_bound_holds == (rep.sup_e_tilde <= rep.gamma)


def test_window_selects_samples_and_bad_window_raises():
    r, _ = _synthetic(lambda t: np.where(t < 1.0, 100.0 * t, 0.0))  # a ramp, then 0
    early, _ = stability_report(r, t_start=0.0)
    late, _ = stability_report(r, t_start=2.0)
    assert early.mu == pytest.approx(99.9 / 1e-3, rel=1e-9)  # the jump e(0.999 s) → 0
    assert late.mu < 1e-9 and late.window_start == 2.0
    with pytest.raises(ParameterError, match="window"):
        stability_report(r, t_start=10.0)


def test_not_an_apidsmc_run():
    r = _Result(controller=SimpleNamespace(), settings=None, t=np.zeros(3), logs={})
    with pytest.raises(ParameterError, match="APIDSMC"):
        lumped_disturbance(r)


# ---------------------------------------------------------------- on the paper's run
@pytest.fixture(scope="module")
def short08():
    s = apply_overrides(load_scenario("paper-08"), SHORT)
    return s, run_scenario(s)


def test_observer_and_model_readings_of_e_agree(short08):
    """Two independent readings of e: the exact observer identity and the model (27)–(28)."""
    _, r = short08
    e_obs = disturbance_from_observer(r)
    e_mod = disturbance_from_model(r)
    scale = np.max(np.abs(e_obs))
    assert scale > 10.0  # the impact makes e large: the check has something to compare
    # θ̈r as a forward difference is O(T) off: agree to 1 % of the scale, exactly elsewhere
    assert np.max(np.abs(e_obs - e_mod)) < 1e-2 * scale
    assert np.median(np.abs(e_obs - e_mod)) < 1e-9 * scale


def test_paper_08_report(short08):
    s, r = short08
    rep, tr, _ = scenario_stability(s, result=r)
    assert rep.window_start == 4.0 and rep.e_source == "observer"
    assert rep.k_s_condition is False and rep.k_s_margin == pytest.approx(-0.4)  # k_s = 0.1
    assert rep.observer_condition is True and rep.observer_margin == pytest.approx(3.5)
    assert rep.mu > 0 and rep.sup_sigma > 0
    w = tr["window"]
    assert rep.sup_sigma == pytest.approx(np.max(np.abs(np.asarray(r["sigma"])[:-1][w])))
    assert rep.e_tilde_bound_holds and rep.sigma_bound_holds
    fig = stability_figure(rep, tr)
    assert len(fig.axes) == 2


def test_no_observer_reads_e_from_model():
    s = apply_overrides(load_scenario("paper-08-no-do"), SHORT)
    rep, tr, _ = scenario_stability(s)
    assert rep.e_source == "model"
    np.testing.assert_array_equal(tr["e_hat"], 0.0)
    np.testing.assert_array_equal(tr["e_tilde"], tr["e"])


def test_cli_stability_json_and_figure(tmp_path):
    from flexarm.cli import app

    sets = [a for kv in SHORT for a in ("--set", kv)]
    out = CliRunner().invoke(app, ["stability", "paper-08", *sets, "--json", "-o",
                                   str(tmp_path)])
    assert out.exit_code == 0, out.output
    rec = json.loads(out.stdout)
    for key in ("k_s_condition", "observer_condition", "mu", "gamma", "sigma_bound",
                "sup_e_tilde", "sup_sigma"):
        assert key in rec
    assert rec["k_s_condition"] is False and rec["observer_condition"] is True
    assert (tmp_path / "stability.png").stat().st_size > 1000
    assert json.loads((tmp_path / "stability.json").read_text()) == rec
    bad = CliRunner().invoke(app, ["stability", "paper-08", *sets, "--from", "99"])
    assert bad.exit_code == 2
