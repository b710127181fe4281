"""Finite-element Euler–Bernoulli beam with tip mass (flexarm.plant.beam)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from flexarm.errors import ParameterError
from flexarm.plant.beam import (
    BeamProperties,
    assemble,
    cantilever_deflection,
    closed_form_beta_l,
    closed_form_frequencies,
    damping_matrix,
    energy,
    frequency_equation,
    modal_frequencies,
    rigid_body_coupling,
    shape_functions,
    static_deflection,
    static_displacement,
)

# Table I of the paper, read in SI: carbon-fibre rod, 2.8 mm diameter, 43.71 g tip mass.
TABLE1 = {"length": 0.98, "youngs_modulus": 271e9, "diameter": 2.8e-3, "density": 1800.0,
              "tip_mass": 43.71e-3}


def table1(n_elements: int = 10, **changes) -> BeamProperties:
    p = BeamProperties.from_material(**TABLE1, n_elements=n_elements)
    return p.replace(**changes) if changes else p


# --------------------------------------------------------------------------- properties
def test_from_material_section_properties():
    p = table1()
    d = 2.8e-3
    assert p.flexural_rigidity == pytest.approx(271e9 * math.pi * d**4 / 64, rel=1e-14)
    assert p.mass_per_length == pytest.approx(1800.0 * math.pi * d**2 / 4, rel=1e-14)
    # c = 3EI/l = 2.503 N·m/rad (spec §2: Table I prints 2.51)
    assert p.cantilever_stiffness == pytest.approx(2.5030, abs=5e-4)
    assert p.mass_ratio == pytest.approx(43.71e-3 / (p.mass_per_length * 0.98), rel=1e-14)


@pytest.mark.parametrize(
    "field, value",
    [
        ("flexural_rigidity", -1.0),
        ("flexural_rigidity", float("nan")),
        ("length", 0.0),
        ("mass_per_length", float("inf")),
        ("mass_per_length", 0.0),
        ("tip_mass", -1e-3),
        ("tip_inertia", float("nan")),
        ("stiffness_damping", -1e-4),
        ("n_elements", 0),
        ("n_elements", 2.5),
        ("n_elements", True),
    ],
)
def test_bad_inputs_name_the_field(field, value):
    good = {"length": 1.0, "flexural_rigidity": 1.0, "mass_per_length": 0.1, "tip_mass": 0.05,
                "n_elements": 4}
    good[field] = value
    with pytest.raises(ParameterError, match=rf"BeamProperties\.{field} = ") as info:
        BeamProperties(**good)
    assert "valid range" in str(info.value)


def test_from_material_rejects_bad_material():
    with pytest.raises(ParameterError, match="youngs_modulus = nan"):
        BeamProperties.from_material(0.98, float("nan"), 2.8e-3, 1800.0, 0.04, 4)
    with pytest.raises(ParameterError, match=r"diameter = -0\.001"):
        BeamProperties.from_material(0.98, 271e9, -1e-3, 1800.0, 0.04, 4)
    with pytest.raises(ParameterError, match="n_elements = 0"):
        BeamProperties.from_material(0.98, 271e9, 2.8e-3, 1800.0, 0.04, 0)


def test_properties_are_frozen():
    p = table1()
    with pytest.raises(AttributeError):
        p.length = 2.0  # type: ignore[misc]


# --------------------------------------------------------------------------- assembly
def test_assemble_shapes_symmetry_and_mass():
    p = table1(n_elements=5)
    M, K = assemble(p)
    assert M.shape == K.shape == (10, 10)
    np.testing.assert_array_equal(M, M.T)
    np.testing.assert_array_equal(K, K.T)
    assert np.all(np.linalg.eigvalsh(M) > 0) and np.all(np.linalg.eigvalsh(K) > 0)
    # the tip mass sits on the tip w DOF only
    e_tip = np.zeros(10)
    e_tip[-2] = 1.0
    M0, _ = assemble(p.replace(tip_mass=0.0))
    assert e_tip @ (M - M0) @ e_tip == pytest.approx(p.tip_mass, rel=1e-14)


# --------------------------------------------------------------------------- frequencies
def test_frequency_equation_roots_mass_ratio_zero():
    bl = closed_form_beta_l(0.0, 3)
    np.testing.assert_allclose(bl, [1.8751, 4.6941, 7.8548], atol=1e-4)
    assert np.all(np.abs(frequency_equation(bl, 0.0)) < 1e-9 * np.cosh(bl))


def test_frequency_equation_roots_with_tip_mass():
    mu = table1().mass_ratio
    bl = closed_form_beta_l(mu, 3)
    assert np.all(np.abs(frequency_equation(bl, mu)) < 1e-9 * mu * bl * np.cosh(bl))
    # a tip mass lowers every root below the μ = 0 ones
    assert np.all(bl < [1.8751, 4.6941, 7.8548])
    np.testing.assert_allclose(bl, [0.916054, 3.955444, 7.085855], atol=2e-6)


@pytest.mark.parametrize("tip_mass", [43.71e-3, 0.0])
def test_fe_frequencies_match_closed_form(tip_mass):
    p = table1(n_elements=10, tip_mass=tip_mass)
    fe = modal_frequencies(p, 3)
    exact = closed_form_frequencies(p, 3)
    rel = fe / exact - 1.0
    assert np.all(np.abs(rel) < 5e-3)
    assert np.all(rel > 0)  # consistent mass: Rayleigh–Ritz upper bounds
    # measured with 10 elements: ≤ 3e-4 (mode 3); the first mode is far better
    assert abs(rel[0]) < 2e-6
    if tip_mass:
        np.testing.assert_allclose(exact, [7.504760, 139.9216, 449.0335], rtol=1e-6)
    else:
        np.testing.assert_allclose(exact, [31.44452, 197.0595, 551.7722], rtol=1e-6)


@pytest.mark.parametrize("tip_mass", [43.71e-3, 0.0])
def test_first_frequency_converges_monotonically(tip_mass):
    base = table1(tip_mass=tip_mass)
    exact = closed_form_frequencies(base, 1)[0]
    errs = [modal_frequencies(base.replace(n_elements=n), 1)[0] / exact - 1.0
            for n in (1, 2, 4, 8, 16)]
    errs = np.array(errs)
    assert np.all(errs > 0)
    assert np.all(np.diff(errs) < 0)
    # O(h⁴) convergence of cubic elements: halving h divides the error by about 16
    ratios = errs[:-1] / errs[1:]
    assert np.all(ratios > 8.0), ratios


def test_light_beam_limit_is_lumped_cantilever():
    """ρA → 0: ω1 → √(3EI/(m_tip l³)), the lumped model's √(c/(m l²)), c = 3EI/l."""
    base = table1()
    l, EI, m = base.length, base.flexural_rigidity, base.tip_mass
    w_lumped = math.sqrt(3.0 * EI / (m * l**3))
    assert w_lumped == pytest.approx(math.sqrt(base.cantilever_stiffness / (m * l**2)), rel=1e-14)
    diffs = []
    for mu in (1e-2, 1e-4, 1e-6):
        p = base.replace(mass_per_length=mu * m / l)
        diffs.append(modal_frequencies(p, 1)[0] / w_lumped - 1.0)
        # Rayleigh: effective mass m + (33/140) ρA l  →  δω/ω ≈ −(33/280) μ
        assert diffs[-1] == pytest.approx(-33.0 / 280.0 * mu, rel=2e-3)
    assert abs(diffs[-1]) < 2e-7  # stated tolerance at μ = 1e-6
    assert abs(diffs[0]) > 1e-3  # and a heavier beam is visibly different


def test_n_modes_is_checked():
    with pytest.raises(ParameterError, match="n_modes"):
        modal_frequencies(table1(n_elements=2), 5)
    with pytest.raises(ParameterError, match="tip_inertia"):
        closed_form_frequencies(table1(tip_inertia=1e-6), 1)


# --------------------------------------------------------------------------- statics
@pytest.mark.parametrize("lam", [0.5, 0.7, 0.8])
def test_static_point_load_at_node_is_exact(lam):
    p = table1(n_elements=10)
    l, EI, F = p.length, p.flexural_rigidity, 0.37
    a = lam * l
    got = static_deflection(p, [(a, F)], [a, l])
    want = cantilever_deflection(EI, a, F, np.array([a, l]))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)
    assert want[1] > want[0] > 0
    # the nodal FE solution of the dynamic model's mesh agrees (load at node 10λ)
    q = static_displacement(p, [(a, F)])
    j = round(10 * lam)
    assert q[2 * j - 2] == pytest.approx(want[0], rel=1e-9)
    assert q[-2] == pytest.approx(want[1], rel=1e-9)
    # tip slope, x > a: w' = F a²/(2EI)
    assert q[-1] == pytest.approx(F * a**2 / (2 * EI), rel=1e-9)


def test_static_load_off_node_and_superposition():
    p = table1(n_elements=3)  # 0.5 l, 0.7 l are not nodes of this mesh
    l, EI = p.length, p.flexural_rigidity
    loads = [(0.5 * l, 0.2), (0.7 * l, -0.05), (l, 0.1)]
    x = np.linspace(0.0, l, 41)
    got = static_deflection(p, loads, x)
    want = sum(cantilever_deflection(EI, a, F, x) for a, F in loads)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.max(np.abs(want)))
    # consistent-load nodal solution on the coarse mesh: exact at the nodes
    q = static_displacement(p, loads)
    at_nodes = sum(cantilever_deflection(EI, a, F, p.nodes[1:]) for a, F in loads)
    np.testing.assert_allclose(q[0::2], at_nodes, rtol=1e-9)


def test_static_load_rejects_off_beam():
    p = table1()
    with pytest.raises(ParameterError, match="point_loads"):
        static_deflection(p, [(1.5, 1.0)], [0.5])
    with pytest.raises(ParameterError, match="point_loads"):
        static_displacement(p, [(0.5, float("nan"))])


def test_cantilever_closed_form_values():
    # tip load: δ = F l³/(3EI); x ≤ a branch and x > a branch meet at x = a
    assert cantilever_deflection(2.0, 1.0, 3.0, 1.0) == pytest.approx(0.5, rel=1e-15)
    assert cantilever_deflection(2.0, 0.5, 3.0, 1.0) == pytest.approx(3 * 0.25 * 2.5 / 12)


# --------------------------------------------------------------------------- rotating beam
def test_rigid_body_coupling_against_quadrature_and_statics():
    p = table1(n_elements=6)
    m_rt, j_beam = rigid_body_coupling(p)
    l, rhoA, m = p.length, p.mass_per_length, p.tip_mass
    assert j_beam == pytest.approx(rhoA * l**3 / 3 + m * l**2, rel=1e-14)
    # independent Gauss quadrature of ∫ρA x N(x) dx
    xg, wg = np.polynomial.legendre.leggauss(6)
    ref = np.zeros(2 * (p.n_elements + 1))
    for e, (xa, xb) in enumerate(zip(p.nodes[:-1], p.nodes[1:], strict=False)):
        h = xb - xa
        xi = 0.5 * (xg + 1.0)
        ref[2 * e:2 * e + 4] += rhoA * 0.5 * h * (wg * (xa + xi * h)) @ shape_functions(xi, h)
    ref = ref[2:]
    ref[-2] += m * l
    np.testing.assert_allclose(m_rt, ref, rtol=1e-13, atol=1e-18)
    # M_rθ · q = ∫ρA x w dx + m l w(l); tip-load static shape: w = F x²(3l − x)/(6EI)
    F, EI = 1.0, p.flexural_rigidity
    q = static_displacement(p, [(l, F)])
    want = rhoA * F / (6 * EI) * 11 * l**5 / 20 + m * l * F * l**3 / (3 * EI)
    assert m_rt @ q == pytest.approx(want, rel=1e-12)


def _rotating_matrices(p: BeamProperties, j_hub: float):
    M, K = assemble(p)
    m_rt, j_beam = rigid_body_coupling(p)
    n = M.shape[0]
    Mf = np.zeros((n + 1, n + 1))
    Mf[0, 0] = j_hub + j_beam
    Mf[0, 1:] = Mf[1:, 0] = m_rt
    Mf[1:, 1:] = M
    Kf = np.zeros_like(Mf)
    Kf[1:, 1:] = K
    return Mf, Kf


def test_rotating_beam_without_hub_inertia_is_pinned_free():
    """J_hub = 0, no tip mass: a pinned–free beam, tan βl = tanh βl (βl = 3.9266, 7.0686)."""
    p = table1(n_elements=12, tip_mass=0.0)
    Mf, Kf = _rotating_matrices(p, 0.0)
    w2 = scipy.linalg.eigh(Kf, Mf, eigvals_only=True, subset_by_index=[0, 2])
    scale = math.sqrt(p.flexural_rigidity / (p.mass_per_length * p.length**4))
    assert abs(w2[0]) < 1e-8 * w2[1]  # rigid rotation
    np.testing.assert_allclose(np.sqrt(w2[1:]), np.array([3.92660231, 7.06858275])**2 * scale,
                               rtol=1e-4)


def test_rotating_light_beam_matches_lumped_two_inertia_mode():
    """ρA → 0 with hub inertia J: ω² = c (1/J + 1/(m l²)), c = 3EI/l (the lumped model)."""
    base = table1(n_elements=4)
    p = base.replace(mass_per_length=1e-6 * base.tip_mass / base.length)
    m, l, c = p.tip_mass, p.length, p.cantilever_stiffness
    j_hub = 0.5 * m * l**2
    Mf, Kf = _rotating_matrices(p, j_hub)
    w2 = scipy.linalg.eigh(Kf, Mf, eigvals_only=True, subset_by_index=[0, 1])
    assert math.sqrt(w2[1]) == pytest.approx(math.sqrt(c * (1 / j_hub + 1 / (m * l**2))), rel=1e-5)
    # very large hub inertia: back to the clamped beam
    Mf, Kf = _rotating_matrices(table1(), 1e9)
    w2 = scipy.linalg.eigh(Kf, Mf, eigvals_only=True, subset_by_index=[1, 1])
    assert math.sqrt(w2[0]) == pytest.approx(modal_frequencies(table1(), 1)[0], rel=1e-7)


# --------------------------------------------------------------------------- dynamics
def _free_vibration(p: BeamProperties, t_end: float):
    """Integrate M q̈ + C q̇ + K q = 0 from a static tip-load shape (1 cm), plus D' = q̇ᵀCq̇."""
    M, K = assemble(p)
    C = damping_matrix(p, K)
    A = np.linalg.solve(M, K)
    B = np.linalg.solve(M, C)
    n = M.shape[0]
    q0 = static_displacement(p, [(p.length, 1.0)])
    q0 *= 0.01 / q0[-2]

    def rhs(t, y):
        q, v = y[:n], y[n:2 * n]
        return np.concatenate([v, -A @ q - B @ v, [v @ C @ v]])

    y0 = np.concatenate([q0, np.zeros(n), [0.0]])
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-10, atol=1e-12,
                    t_eval=np.linspace(0.0, t_end, 400))
    assert sol.success
    E = energy(p, sol.y[:n], sol.y[n:2 * n], (M, K))
    return E, sol.y[-1], q0


def test_free_vibration_conserves_energy():
    p = table1(n_elements=3)
    t_end = 1.2 * 2 * math.pi / modal_frequencies(p, 1)[0]  # a little over one period
    E, dissipated, q0 = _free_vibration(p, t_end)
    M, K = assemble(p)
    assert E[0] == pytest.approx(0.5 * q0 @ K @ q0, rel=1e-14)
    assert np.max(np.abs(E / E[0] - 1.0)) < 1e-7
    assert np.all(dissipated == 0.0)


def test_rayleigh_damping_never_increases_energy():
    p = table1(n_elements=3, stiffness_damping=1e-3)
    t_end = 1.2 * 2 * math.pi / modal_frequencies(p, 1)[0]
    E, dissipated, _ = _free_vibration(p, t_end)
    assert np.all(np.diff(E) <= 1e-12 * E[0])
    # energy balance E(t) + ∫ q̇ᵀ C q̇ dt = E(0)
    assert np.max(np.abs((E + dissipated) / E[0] - 1.0)) < 1e-7
    # mode 1 (ζ1 = β ω1/2 ≈ 0.004) dominates: E(t_end)/E0 ≈ exp(−β ω1² t_end) ≈ 0.94
    w1 = modal_frequencies(p, 1)[0]
    assert E[-1] / E[0] == pytest.approx(math.exp(-1e-3 * w1**2 * t_end), abs=0.02)
    assert E[-1] / E[0] < 0.97


def test_energy_vectorised_and_checked():
    p = table1(n_elements=2)
    M, K = assemble(p)
    rng = np.random.default_rng(1)
    q = rng.normal(size=(4, 5))
    v = rng.normal(size=(4, 5))
    e = energy(p, q, v)
    assert e.shape == (5,)
    want = 0.5 * v[:, 2] @ M @ v[:, 2] + 0.5 * q[:, 2] @ K @ q[:, 2]
    assert e[2] == pytest.approx(want, rel=1e-14)
    with pytest.raises(ParameterError, match="first dimension"):
        energy(p, np.zeros(3), np.zeros(3))
