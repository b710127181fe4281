"""The APIDSMC + DO loop linearised about the contact equilibrium, against closed forms and runs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import curve_fit

from flexarm.analysis.closed_loop import (
    STATES,
    closed_loop_affine,
    closed_loop_eigenvalues,
    closed_loop_equilibrium,
    settled_gains,
    spectral_abscissa,
)
from flexarm.analysis.linear import contact_equilibrium, linear_matrices
from flexarm.errors import ParameterError
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario

GAINS = {"K_P": 17.4, "K_I": 1.0, "K_D": 19.1, "lambda_hat": 0.8}  # ≈ paper-08 at t_f


@pytest.fixture(scope="module")
def paper08():
    return load_scenario("paper-08")


def test_equilibrium_presses_with_the_desired_force(paper08):
    """Nominal = true plant, λ̂ = λ: X* of the loop is the plant at rest pressing with F_d
    (eq. 23 makes k_p ε = F̂e meet θr = θc^f at F_d), the fictitious arm on the real one."""
    s = paper08
    A, f0 = closed_loop_affine(s.plant, s.controller, **GAINS)
    X = closed_loop_equilibrium(A, f0)
    x_eq, _ = contact_equilibrium(s.plant, s.controller.desired_force)
    np.testing.assert_allclose(X[:5], x_eq, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(X[5:8], x_eq[2:5], rtol=1e-9, atol=1e-12)
    assert X[STATES.index("d_hat")] == pytest.approx(0.0, abs=1e-9)  # nothing left to estimate


def test_fictitious_arm_modes_are_the_held_contact_link(paper08):
    """Block III's copy is driven by θm only: its link modes (motor held) are loop eigenvalues."""
    s = paper08
    A, _ = closed_loop_affine(s.plant, s.controller, **GAINS)
    eig = closed_loop_eigenvalues(A)
    held = np.linalg.eigvals(linear_matrices(s.nominal, True, "held")[0])
    for h in held:
        assert np.min(np.abs(eig - h)) < 1e-8 * abs(h)


def test_contact_loop_is_stable_and_the_free_loop_is_not(paper08):
    s = paper08
    A, _ = closed_loop_affine(s.plant, s.controller, **GAINS)
    assert spectral_abscissa(A) < 0
    A_free, _ = closed_loop_affine(s.plant, s.controller, **GAINS, contact=False)
    assert len(closed_loop_eigenvalues(A_free, contact=False)) == len(STATES) - 2
    assert spectral_abscissa(A_free, contact=False) > 0  # non-collocated y = θt^f, undamped link


def test_bad_options(paper08):
    with pytest.raises(ParameterError, match="sat"):
        closed_loop_affine(paper08.plant, paper08.controller, **GAINS, sat="half")
    c = paper08.controller.replace(feedforward="abs")
    with pytest.raises(ParameterError, match="abs"):
        closed_loop_affine(paper08.plant, c, **GAINS)


FROZEN = ["plant.friction.coulomb_torque=0.0", "controller.eta1=0.0", "controller.eta2=0.0",
          "controller.eta3=0.0", "controller.learning_rate=0.0",
          "controller.initial_contact_ratio=0.8", "sim.duration=30.0"]


def test_linear_loop_predicts_the_nonlinear_slow_ringing(paper08):
    """The linear assumptions made true in the run (no Coulomb friction, gains and λ̂ frozen):
    the force's slow ringing after contact has the dominant linear pole ("outside" the
    boundary layer, as |σ| ≫ φ there), fitted without using it as the start."""
    s = apply_overrides(paper08, FROZEN)
    c = s.controller
    r = run_scenario(s)
    assert r.success
    t, F = r.t, np.asarray(r["contact_force"])
    w = (t >= 8.0) & (t < 30.0)
    assert np.all(np.asarray(r["contact"])[w] == 1)

    def ring(tt, amp, rate, om, ph, b, rr):
        x = tt - 8.0
        return amp * np.exp(rate * x) * np.cos(om * x + ph) + b * np.exp(rr * x)

    p, _ = curve_fit(ring, t[w], F[w] - c.desired_force, p0=[5, -0.5, 0.5, 0, 1, -1], maxfev=20000)
    g = {"K_P": c.KP0, "K_I": c.KI0, "K_D": c.KD0, "lambda_hat": 0.8}
    eig = closed_loop_eigenvalues(closed_loop_affine(s.plant, c, **g, sat="outside")[0])
    dom = eig[np.argmax(eig.real)]
    assert p[1] == pytest.approx(dom.real, rel=0.15)
    assert abs(p[2]) == pytest.approx(abs(dom.imag), rel=0.15)


def test_settled_gains_from_a_run():
    s = apply_overrides(load_scenario("paper-08"), ["sim.duration=4.0", "metrics.t_p=3.5"])
    g = settled_gains(run_scenario(s))
    assert set(g) == {"K_P", "K_I", "K_D", "lambda_hat"}
    assert 0.2 <= g["lambda_hat"] <= 0.95
