"""The fit recovers a known plant from its own log; its intervals are honest; what the log
cannot determine is said, not returned."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm.identification import ExperimentLog, IdentifiabilityError, excite, identify
from flexarm.identification.excite import measured_signals
from flexarm.identification.fit import fit_percent, noise_level
from flexarm.params import SensorParams

from .conftest import BASE, TRUTH, truth_scenario, value


def _log(e, signals, sensors=None):
    sig = measured_signals(e.result, sensors or SensorParams())
    return ExperimentLog(t=e.t, voltage=e.voltage, signals={k: sig[k] for k in signals},
                         source="synthetic")


def test_noise_free_the_six_parameters_are_recovered(noise_free):
    """J, v, Γ_c, c, m and k_e from θm and Γ_l, starting from the paper's values (the
    truth differs by 10–25 %): within 0.5 % (in fact to ~1e-6), in seconds."""
    truth = truth_scenario()
    log = _log(noise_free, ("motor_angle", "coupling_torque"))
    ident = identify(log, BASE, list(TRUTH), check=False)
    for key in TRUTH:
        assert ident.estimates[key] == pytest.approx(value(truth, key), rel=5e-3), key
        assert ident.estimates[key] == pytest.approx(value(truth, key), rel=1e-5), key
        assert ident.starts[key] == value(BASE, key)
    assert ident.converged and ident.n_evaluations < 400
    assert min(ident.fit_percent.values()) > 99.99
    # the identified scenario is the truth's plant where it was fitted, the base elsewhere
    assert ident.scenario.plant.link.length == BASE.plant.link.length
    assert ident.scenario.plant.link.stiffness == ident.estimates["plant.link.stiffness"]


def test_a_wrong_coefficient_is_noticed(noise_free):
    """Mutation: the log of a plant with another Coulomb torque is not fitted by the
    truth's value; fitted, that torque is found again."""
    log = _log(noise_free, ("motor_angle", "coupling_torque"))
    fixed = identify(log, truth_scenario(), ["plant.link.tip_mass"], check=False)
    assert fixed.estimates["plant.link.tip_mass"] == pytest.approx(
        value(truth_scenario(), "plant.link.tip_mass"), rel=1e-9)
    other = truth_scenario(**{"plant.friction.coulomb_torque": 1.0})
    off = identify(log, other, ["plant.link.tip_mass"], check=False)
    assert min(off.fit_percent.values()) < min(fixed.fit_percent.values()) - 0.1
    both = identify(log, other, ["plant.friction.coulomb_torque"], check=False)
    assert both.estimates["plant.friction.coulomb_torque"] == pytest.approx(1.2, rel=1e-6)


def test_the_intervals_cover_the_truth(noise_free):
    """40 logs, each its own PRBS and sensor noise (encoder quantum 3.8e-4 rad, Γ_l noise
    0.05 N m): every 95 % interval of the five free-motion parameters covers the truth in
    at least 90 % of them (3-s logs without contact, to keep the suite quick; the six
    parameters with contact: tests marked slow)."""
    keys = [k for k in TRUTH if not k.startswith("plant.environment")]
    truth = truth_scenario()
    covered = dict.fromkeys(keys, 0)
    n = 40
    for seed in range(n):
        e = excite(truth, "prbs", amplitude=3.0, offset=0.0, period=0.2, seed=seed,
                   duration=3.0)
        sensors = SensorParams(encoder_resolution=3.8e-4, torque_noise_std=0.05, seed=seed)
        ident = identify(_log(e, ("motor_angle", "coupling_torque"), sensors), BASE, keys,
                         check=False)
        for k in keys:
            low, high = ident.ci95[k]
            covered[k] += low <= value(truth, k) <= high
    assert all(c >= 0.9 * n for c in covered.values()), covered


@pytest.mark.slow
def test_the_intervals_cover_the_truth_with_contact():
    truth = truth_scenario()
    covered = dict.fromkeys(TRUTH, 0)
    n = 40
    for seed in range(n):
        # +1.5 V: every one of these PRBS touches the surface (at +1 V two of 40 do not)
        e = excite(truth, "prbs", amplitude=3.0, offset=1.5, period=0.2, seed=seed)
        assert e.result.signals["contact"].mean() > 0.02
        sensors = SensorParams(encoder_resolution=3.8e-4, torque_noise_std=0.05, seed=seed)
        ident = identify(_log(e, ("motor_angle", "coupling_torque"), sensors), BASE,
                         list(TRUTH), check=False)
        for k in TRUTH:
            low, high = ident.ci95[k]
            covered[k] += low <= value(truth, k) <= high
    assert all(c >= 0.9 * n for c in covered.values()), covered


def test_the_surface_from_a_log_without_contact_is_not_determined():
    e = excite(truth_scenario(), "prbs", amplitude=3.0, offset=0.0, period=0.2, seed=1,
               duration=3.0)
    assert e.result.signals["contact"].max() == 0  # never touched
    with pytest.raises(IdentifiabilityError, match=r"plant\.environment\.stiffness: the log "
                                                   r"does not determine it") as info:
        identify(_log(e, ("motor_angle", "coupling_torque")), BASE,
                 ["plant.link.tip_mass", "plant.environment.stiffness"])
    assert len(info.value.problems) >= 1


def test_two_parameters_seen_only_together_are_named():
    """In free motion the link's tip mass and length enter only as m l² (eq. 14 and the
    damping 2ξ√(m l² c)): a log without contact determines the product, not each."""
    e = excite(truth_scenario(), "prbs", amplitude=3.0, offset=0.0, period=0.2, seed=1,
               duration=3.0)
    with pytest.raises(IdentifiabilityError, match=r"plant\.link\.tip_mass and "
                                                   r"plant\.link\.length: correlation") as info:
        identify(_log(e, ("motor_angle", "coupling_torque")), truth_scenario(),
                 ["plant.link.tip_mass", "plant.link.length"])
    ident = info.value.identification  # the fit, kept for a caller who asks
    assert abs(ident.correlation[0, 1]) > 0.99
    assert ident.estimates["plant.link.tip_mass"] * ident.estimates["plant.link.length"] ** 2 \
        == pytest.approx(value(truth_scenario(), "plant.link.tip_mass")
                         * value(truth_scenario(), "plant.link.length") ** 2, rel=1e-6)


def test_the_noise_estimate_and_the_fit_percentage():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 10, 10_001)
    y = np.sin(t) + rng.normal(0, 0.01, t.size)
    assert noise_level(y) == pytest.approx(0.01, rel=0.05)  # Δ²: the sine adds ~1e-6
    assert fit_percent(np.sin(t), np.sin(t)) == 100.0
    assert fit_percent(np.sin(t), np.full_like(t, np.sin(t).mean())) == pytest.approx(0.0, abs=1e-9)
