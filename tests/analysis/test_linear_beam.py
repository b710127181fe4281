"""The beam link's linear models: finite differences of its own rhs, closed-form modes,
the lumped fundamental for a light beam, and the static force gain."""

import math

import numpy as np
import pytest

from flexarm.analysis.linear_beam import beam_matrices
from flexarm.errors import ParameterError
from flexarm.params import plant_preset
from flexarm.plant.layout import BA_DAMP, BA_W2, P_THE
from flexarm.plant.beam_plant import tail
from flexarm.plant.model import plant_vector, rhs


def _beam(lam=0.8, **beam):
    pl = plant_preset("paper", contact_ratio=lam, link_model="beam")
    return pl.replace(beam=dict(pl.beam.model_dump(), **beam)) if beam else pl


@pytest.mark.parametrize("lam", [0.5, 0.8])
@pytest.mark.parametrize("contact", [False, True])
def test_matrices_equal_finite_differences_of_the_beams_rhs(lam, contact):
    pl = _beam(lam)
    A, B, _, _ = beam_matrices(pl, contact)
    p = plant_vector(pl)
    n = A.shape[0]
    mode = np.array([int(contact), 1], dtype=np.int64)
    x0 = np.zeros(n)
    x0[0] = p[P_THE] if contact else 0.0
    f0 = np.zeros(n)
    rhs(x0, mode, 0.3, p, f0)
    for j in range(n):
        xj = x0.copy()
        xj[j] += 1e-6
        fj = np.zeros(n)
        rhs(xj, mode, 0.3, p, fj)
        np.testing.assert_allclose((fj - f0) / 1e-6, A[:, j], rtol=1e-6,
                                   atol=1e-7 * np.max(np.abs(A)))
    f1 = np.zeros(n)
    rhs(x0, mode, 1.3, p, f1)
    np.testing.assert_allclose(f1 - f0, B[:, 0], rtol=1e-9, atol=1e-12)


def test_held_motor_free_beam_has_its_clamped_modes():
    pl = _beam(0.8, modal_damping=0.02)
    A, _, _, _ = beam_matrices(pl, False, motor="held")
    p = plant_vector(pl)
    w2, d = tail(p, BA_W2), tail(p, BA_DAMP)
    expected = [complex(-di / 2, math.sqrt(wi - di * di / 4)) for wi, di in zip(w2, d,
                                                                                 strict=True)]
    got = sorted((z for z in np.linalg.eigvals(A) if z.imag > 0), key=lambda z: z.imag)
    for g, e in zip(got, sorted(expected, key=lambda z: z.imag), strict=True):
        assert abs(g - e) <= 1e-9 * abs(e)


def test_light_beam_fundamental_is_the_lumped_link():
    lumped = plant_preset("paper", contact_ratio=0.8)
    wn = math.sqrt(lumped.link.stiffness / (lumped.link.tip_mass * lumped.link.length ** 2))
    pl = _beam(0.8, mass_per_length=1e-4)
    A, _, _, _ = beam_matrices(pl, False, motor="held")
    w = min(abs(z.imag) for z in np.linalg.eigvals(A) if abs(z.imag) > 1e-9)
    assert w == pytest.approx(wn, rel=2e-3)


def test_static_force_gain_is_torque_over_the_contact_arm():
    pl = _beam(0.7)
    A, B, C, _ = beam_matrices(pl, True)
    A, B, C = A[:-1, :-1], B[:-1], C[:, :-1]  # s mirrors θc − θe in contact: no feedback
    dc = -(C @ np.linalg.solve(A, B))[3, 0]  # u → F_e at rest
    mo = pl.motor
    assert dc == pytest.approx(mo.torque_constant * mo.gear_ratio / (0.7 * pl.link.length),
                               rel=1e-9)


def test_beam_model_is_a_named_state_space():
    control = pytest.importorskip("control")
    from flexarm.analysis.linear_beam import beam_model

    sys = beam_model(_beam(), True)
    assert isinstance(sys, control.StateSpace)
    assert sys.input_labels == ["voltage", "friction_torque"]
    assert sys.state_labels[0] == "θm" and sys.output_labels[-1] == "contact_force"


def test_lumped_plant_is_refused():
    with pytest.raises(ParameterError, match="link_model = 'lumped'"):
        beam_matrices(plant_preset("paper"), False)
