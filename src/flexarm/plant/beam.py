"""Distributed-mass Euler–Bernoulli beam with a tip mass: the finite-element structural core.

The lumped plant (:mod:`flexarm.plant.lumped`) treats the link as a massless
cantilever spring c = 3EI/l carrying the tip mass. This module gives the
structural core of a more truthful plant: a uniform Euler–Bernoulli beam,
clamped at the hub, with a tip mass (and optional tip rotary inertia),
discretised by cubic Hermite beam elements.

Conventions
-----------
* x ∈ [0, l] runs along the undeformed link from the hub (x = 0) to the tip.
* w(x, t) is the elastic deflection in the rotating (hub) frame; the absolute
  transverse displacement of the rotating beam is ``x·θm + w(x, t)``.
* ``n_elements`` equal elements of length h = l/n; node j sits at x_j = j h.
  Each node carries two DOFs, (w_j, w'_j). The clamp removes node 0, so the
  generalised coordinates are ``q = (w_1, w'_1, w_2, w'_2, …, w_n, w'_n)``
  (2n entries); the tip deflection is ``q[2n − 2]``, the tip slope ``q[2n − 1]``.
* Equations of free vibration: ``M q̈ + C q̇ + K q = f`` with Rayleigh
  stiffness-proportional damping C = β K (:func:`damping_matrix`).

Element matrices (element length h, local DOFs (w_a, w'_a, w_b, w'_b))::

    K_e = EI/h³ · [[ 12,   6h,  -12,   6h ],
                   [ 6h,  4h²,  -6h,  2h² ],
                   [-12,  -6h,   12,  -6h ],
                   [ 6h,  2h²,  -6h,  4h² ]]

    M_e = ρA h/420 · [[ 156,   22h,   54,  -13h ],
                      [ 22h,   4h²,  13h,  -3h² ],
                      [  54,   13h,  156,  -22h ],
                      [-13h,  -3h², -22h,   4h² ]]      (consistent mass)

with the Hermite shape functions (ξ = (x − x_a)/h ∈ [0, 1])::

    N1 = 1 − 3ξ² + 2ξ³,  N2 = h(ξ − 2ξ² + ξ³),  N3 = 3ξ² − 2ξ³,  N4 = h(−ξ² + ξ³).

All quantities are SI: m, N, kg, s, rad.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from ..errors import ParameterError

__all__ = [
    "BeamProperties",
    "assemble",
    "cantilever_deflection",
    "closed_form_beta_l",
    "closed_form_frequencies",
    "damping_matrix",
    "energy",
    "frequency_equation",
    "modal_frequencies",
    "rigid_body_coupling",
    "shape_functions",
    "static_deflection",
    "static_displacement",
]


# --------------------------------------------------------------------------- properties
def _check_float(name: str, value, *, low: float, strict: bool, unit: str) -> float:
    """Validate a finite real number ``value`` ≥ low (> low when ``strict``)."""
    bound = f"({low:g}, inf)" if strict else f"[{low:g}, inf)"
    rel = ">" if strict else "≥"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(
            f"BeamProperties.{name} = {value!r}: must be a real number {rel} {low:g} "
            f"(valid range {bound}) [{unit}]"
        )
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(
            f"BeamProperties.{name} = {value!r}: must be a finite number (NaN and inf are not "
            f"allowed; valid range {bound}) [{unit}]"
        )
    if (v <= low) if strict else (v < low):
        raise ParameterError(
            f"BeamProperties.{name} = {value!r}: must be {rel} {low:g} "
            f"(valid range {bound}) [{unit}]"
        )
    return v


@dataclass(frozen=True)
class BeamProperties:
    """Uniform Euler–Bernoulli beam clamped at the hub, with a tip mass.

    Parameters
    ----------
    length : float
        l, beam length, > 0 [m].
    flexural_rigidity : float
        EI, > 0 [N·m²].
    mass_per_length : float
        ρA, > 0 [kg/m] (must be strictly positive: with ρA = 0 the mass matrix
        is singular; use a small value for the light-beam limit).
    tip_mass : float
        m_tip, point mass at x = l, ≥ 0 [kg].
    tip_inertia : float, optional
        J_tip, rotary inertia of the tip mass about its centre, ≥ 0 [kg·m²]
        (default 0).
    stiffness_damping : float, optional
        β, Rayleigh stiffness-proportional coefficient, C = β K, ≥ 0 [s]
        (default 0). Mode i then has damping ratio ζ_i = β ω_i / 2.
    n_elements : int, optional
        Number of equal cubic Hermite elements, integer ≥ 1 (default 10).

    Raises
    ------
    ParameterError
        A field is not a finite number in its range; the message names the
        field, the value and the valid range.
    """

    length: float
    flexural_rigidity: float
    mass_per_length: float
    tip_mass: float
    tip_inertia: float = 0.0
    stiffness_damping: float = 0.0
    n_elements: int = 10

    def __post_init__(self) -> None:
        checks = (
            ("length", 0.0, True, "m"),
            ("flexural_rigidity", 0.0, True, "N·m²"),
            ("mass_per_length", 0.0, True, "kg/m"),
            ("tip_mass", 0.0, False, "kg"),
            ("tip_inertia", 0.0, False, "kg·m²"),
            ("stiffness_damping", 0.0, False, "s"),
        )
        for name, low, strict, unit in checks:
            v = _check_float(name, getattr(self, name), low=low, strict=strict, unit=unit)
            object.__setattr__(self, name, v)
        n = self.n_elements
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ParameterError(
                f"BeamProperties.n_elements = {n!r}: must be an integer ≥ 1 "
                "(valid range [1, inf)) [-]"
            )
        object.__setattr__(self, "n_elements", int(n))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_material(
        cls,
        length: float,
        youngs_modulus: float,
        diameter: float,
        density: float,
        tip_mass: float,
        n_elements: int = 10,
        *,
        tip_inertia: float = 0.0,
        stiffness_damping: float = 0.0,
    ) -> BeamProperties:
        """Solid round rod: I = π d⁴/64, A = π d²/4, EI = E I, ρA = density·A.

        Parameters
        ----------
        length : float
            l [m].
        youngs_modulus : float
            E, > 0 [Pa].
        diameter : float
            d, > 0 [m].
        density : float
            ρ, > 0 [kg/m³].
        tip_mass : float
            m_tip, ≥ 0 [kg].
        n_elements : int, optional
            Number of elements (default 10).
        tip_inertia, stiffness_damping : float, optional
            As in :class:`BeamProperties`.
        """
        for name, value, unit in (
            ("youngs_modulus", youngs_modulus, "Pa"),
            ("diameter", diameter, "m"),
            ("density", density, "kg/m³"),
        ):
            try:
                _check_float(name, value, low=0.0, strict=True, unit=unit)
            except ParameterError as exc:  # re-label: these are constructor arguments
                raise ParameterError(
                    str(exc).replace("BeamProperties.", "BeamProperties.from_material.")
                ) from None
        d = float(diameter)
        inertia = math.pi * d**4 / 64.0  # second moment of area of a solid disc
        area = math.pi * d**2 / 4.0
        return cls(
            length=length,
            flexural_rigidity=float(youngs_modulus) * inertia,
            mass_per_length=float(density) * area,
            tip_mass=tip_mass,
            tip_inertia=tip_inertia,
            stiffness_damping=stiffness_damping,
            n_elements=n_elements,
        )

    # ------------------------------------------------------------------ derived
    @property
    def beam_mass(self) -> float:
        """ρA l, mass of the beam alone [kg]."""
        return self.mass_per_length * self.length

    @property
    def mass_ratio(self) -> float:
        """m_tip/(ρA l) [-], the parameter of :func:`frequency_equation`."""
        return self.tip_mass / self.beam_mass

    @property
    def cantilever_stiffness(self) -> float:
        """c = 3EI/l, the lumped model's rotational stiffness [N·m/rad]."""
        return 3.0 * self.flexural_rigidity / self.length

    @property
    def n_dof(self) -> int:
        """2 n_elements, number of elastic DOFs after the clamp."""
        return 2 * self.n_elements

    @property
    def nodes(self) -> np.ndarray:
        """Node positions x_j = j l/n, j = 0 … n (node 0 is clamped) [m]."""
        return np.linspace(0.0, self.length, self.n_elements + 1)

    def replace(self, **changes) -> BeamProperties:
        """A validated copy with some fields changed."""
        data = {f: getattr(self, f) for f in self.__dataclass_fields__}
        for key in changes:
            if key not in data:
                raise ParameterError(
                    f"BeamProperties.{key}: unknown field; valid fields are {sorted(data)}"
                )
        data.update(changes)
        return BeamProperties(**data)


# --------------------------------------------------------------------------- elements
def _element_stiffness(EI: float, h: float) -> np.ndarray:
    """Hermite beam element stiffness K_e = EI/h³ [...] (module docstring)."""
    return (EI / h**3) * np.array(
        [
            [12.0, 6.0 * h, -12.0, 6.0 * h],
            [6.0 * h, 4.0 * h * h, -6.0 * h, 2.0 * h * h],
            [-12.0, -6.0 * h, 12.0, -6.0 * h],
            [6.0 * h, 2.0 * h * h, -6.0 * h, 4.0 * h * h],
        ]
    )


def _element_mass(rhoA: float, h: float) -> np.ndarray:
    """Consistent element mass M_e = ρA h/420 [...] = ∫ρA Nᵀ N dx (module docstring)."""
    return (rhoA * h / 420.0) * np.array(
        [
            [156.0, 22.0 * h, 54.0, -13.0 * h],
            [22.0 * h, 4.0 * h * h, 13.0 * h, -3.0 * h * h],
            [54.0, 13.0 * h, 156.0, -22.0 * h],
            [-13.0 * h, -3.0 * h * h, -22.0 * h, 4.0 * h * h],
        ]
    )


def _element_first_moment(rhoA: float, xa: float, h: float) -> np.ndarray:
    """∫_{xa}^{xa+h} ρA x N(x) dx for the four Hermite shape functions.

    With x = xa + ξh: ∫N dξ = (1/2, h/12, 1/2, −h/12) and ∫ξN dξ = (3/20, h/30, 7/20, −h/20).
    """
    m0 = np.array([0.5, h / 12.0, 0.5, -h / 12.0])
    m1 = np.array([3.0 / 20.0, h / 30.0, 7.0 / 20.0, -h / 20.0])
    return rhoA * h * (xa * m0 + h * m1)


def _assemble_mesh(nodes: np.ndarray, EI: float, rhoA: float) -> tuple[np.ndarray, np.ndarray]:
    """Full (unconstrained) beam matrices on an arbitrary mesh, DOFs (w_0, w'_0, …, w_n, w'_n)."""
    n_nodes = nodes.size
    ndof = 2 * n_nodes
    M = np.zeros((ndof, ndof))
    K = np.zeros((ndof, ndof))
    for e in range(n_nodes - 1):
        h = nodes[e + 1] - nodes[e]
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += _element_stiffness(EI, h)
        M[sl, sl] += _element_mass(rhoA, h)
    return M, K


def shape_functions(xi: np.ndarray | float, h: float) -> np.ndarray:
    """Hermite shape functions N1…N4 at local coordinates ξ ∈ [0, 1], shape (…, 4).

    w(x) = N1 w_a + N2 w'_a + N3 w_b + N4 w'_b on an element of length h.
    """
    xi = np.asarray(xi, dtype=float)
    xi2 = xi * xi
    xi3 = xi2 * xi
    return np.stack(
        [1.0 - 3.0 * xi2 + 2.0 * xi3, h * (xi - 2.0 * xi2 + xi3), 3.0 * xi2 - 2.0 * xi3,
         h * (xi3 - xi2)],
        axis=-1,
    )


def _interpolate(nodes: np.ndarray, q_full: np.ndarray, x: np.ndarray) -> np.ndarray:
    """w(x) from full nodal values (w_0, w'_0, …) by Hermite interpolation."""
    idx = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    h = nodes[idx + 1] - nodes[idx]
    xi = (x - nodes[idx]) / h
    N = shape_functions(xi, 1.0)
    N[..., 1] *= h
    N[..., 3] *= h
    dofs = np.stack([2 * idx, 2 * idx + 1, 2 * idx + 2, 2 * idx + 3], axis=-1)
    return np.sum(N * q_full[dofs], axis=-1)


# --------------------------------------------------------------------------- assembly
def assemble(props: BeamProperties) -> tuple[np.ndarray, np.ndarray]:
    """Mass and stiffness matrices (M, K) of the clamped beam with tip mass.

    Parameters
    ----------
    props : BeamProperties

    Returns
    -------
    M, K : ndarray, shape (2n, 2n)
        Consistent mass matrix [kg, kg·m, kg·m²] and stiffness matrix [N/m, N,
        N·m] for q = (w_1, w'_1, …, w_n, w'_n). The hub node's w and w' are removed
        (clamp in the rotating frame); m_tip is added to M at the tip w DOF and
        J_tip at the tip slope DOF:
        ``T = ½ ∫ρA ẇ² dx + ½ m_tip ẇ(l)² + ½ J_tip ẇ'(l)²``, ``V = ½ ∫EI w''² dx``.
    """
    M, K = _assemble_mesh(props.nodes, props.flexural_rigidity, props.mass_per_length)
    M = M[2:, 2:].copy()  # clamp: drop w_0, w'_0
    K = K[2:, 2:].copy()
    M[-2, -2] += props.tip_mass
    M[-1, -1] += props.tip_inertia
    return M, K


def damping_matrix(props: BeamProperties, K: np.ndarray | None = None) -> np.ndarray:
    """Rayleigh stiffness-proportional damping C = β K [N·s/m …]; ζ_i = β ω_i / 2."""
    if K is None:
        K = assemble(props)[1]
    return props.stiffness_damping * K


def modal_frequencies(props: BeamProperties, n_modes: int) -> np.ndarray:
    """Lowest ``n_modes`` undamped natural angular frequencies [rad/s] of the FE model.

    Solves the generalised eigenproblem K φ = ω² M φ with :func:`scipy.linalg.eigh`,
    posed as the inverse pencil M φ = ω⁻² K φ (``eigh(M, K)``, largest ω⁻²).
    Both have the same eigenpairs, but ``eigh(K, M)`` loses the lowest eigenvalues
    to round-off relative to the highest (error ~ ε ω_max²/ω_1², about 1e-7 in ω_1
    for 32 elements, and worse as ρA → 0 where M is nearly singular), whereas the
    inverse pencil resolves the lowest modes to near round-off.

    Parameters
    ----------
    props : BeamProperties
    n_modes : int
        1 ≤ n_modes ≤ 2 n_elements.

    Returns
    -------
    ndarray, shape (n_modes,)
        ω_1 < ω_2 < … [rad/s].
    """
    _check_modes(n_modes, props.n_dof)
    M, K = assemble(props)
    n = M.shape[0]
    inv_w2 = scipy.linalg.eigh(M, K, eigvals_only=True, subset_by_index=[n - n_modes, n - 1])
    return np.sort(1.0 / np.sqrt(inv_w2))


def _check_modes(n_modes, limit: int | None) -> None:
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ParameterError(f"n_modes = {n_modes!r}: must be an integer ≥ 1")
    if limit is not None and n_modes > limit:
        raise ParameterError(
            f"n_modes = {n_modes!r}: the model has only {limit} DOFs (valid range [1, {limit}]); "
            "increase n_elements"
        )


# --------------------------------------------------------------------------- closed form
def frequency_equation(beta_l, mass_ratio: float):
    """Clamped–free beam with tip mass: characteristic function of βl.

    ``1 + cos βl cosh βl + μ βl (cos βl sinh βl − sin βl cosh βl) = 0``, μ = m_tip/(ρA l),
    with β⁴ = ρA ω²/EI (tip rotary inertia neglected). For μ = 0 the roots are
    βl = 1.8751, 4.6941, 7.8548, ….

    Parameters
    ----------
    beta_l : float or ndarray
        βl [-].
    mass_ratio : float
        μ ≥ 0 [-].
    """
    b = np.asarray(beta_l, dtype=float)
    c, s, ch, sh = np.cos(b), np.sin(b), np.cosh(b), np.sinh(b)
    out = 1.0 + c * ch + mass_ratio * b * (c * sh - s * ch)
    return out if out.ndim else float(out)


def _scaled_frequency_equation(b: float, mu: float) -> float:
    """frequency_equation / cosh βl: same roots, no overflow for large βl."""
    return 1.0 / math.cosh(b) + math.cos(b) + mu * b * (math.cos(b) * math.tanh(b) - math.sin(b))


def closed_form_beta_l(mass_ratio: float, n_modes: int) -> np.ndarray:
    """The first ``n_modes`` positive roots βl of :func:`frequency_equation`.

    Roots are bracketed by scanning βl on a grid of step 0.01 (roots are about π
    apart) and refined with :func:`scipy.optimize.brentq`.
    """
    _check_modes(n_modes, None)
    mu = float(mass_ratio)
    if not math.isfinite(mu) or mu < 0.0:
        raise ParameterError(f"mass_ratio = {mass_ratio!r}: must be a finite number ≥ 0")
    roots: list[float] = []
    step = 0.01
    a = 1e-6
    fa = _scaled_frequency_equation(a, mu)
    while len(roots) < n_modes:
        b = a + step
        fb = _scaled_frequency_equation(b, mu)
        if fa == 0.0:
            roots.append(a)
        elif fa * fb < 0.0:
            roots.append(
                scipy.optimize.brentq(_scaled_frequency_equation, a, b, args=(mu,),
                                      xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
            )
        a, fa = b, fb
    return np.array(roots[:n_modes])


def closed_form_frequencies(props: BeamProperties, n_modes: int) -> np.ndarray:
    """Exact natural angular frequencies [rad/s] of the continuous clamped beam with tip mass.

    ω_i = (β_i l)² √(EI/(ρA l⁴)), β_i l the roots of :func:`frequency_equation` with
    μ = m_tip/(ρA l).

    Raises
    ------
    ParameterError
        If ``props.tip_inertia`` ≠ 0: the frequency equation neglects it.
    """
    if props.tip_inertia != 0.0:
        raise ParameterError(
            f"BeamProperties.tip_inertia = {props.tip_inertia!r}: the closed-form frequency "
            "equation assumes tip_inertia = 0 (valid value 0); use modal_frequencies"
        )
    bl = closed_form_beta_l(props.mass_ratio, n_modes)
    l = props.length
    return bl**2 * math.sqrt(props.flexural_rigidity / (props.mass_per_length * l**4))


# --------------------------------------------------------------------------- statics
def _check_loads(props: BeamProperties, point_loads) -> list[tuple[float, float]]:
    loads = []
    for i, item in enumerate(point_loads):
        try:
            x, f = (float(v) for v in item)
        except (TypeError, ValueError):
            raise ParameterError(
                f"point_loads[{i}] = {item!r}: must be a pair (x position [m], force [N])"
            ) from None
        if not (math.isfinite(x) and math.isfinite(f)):
            raise ParameterError(f"point_loads[{i}] = {item!r}: must be finite numbers")
        if not 0.0 <= x <= props.length * (1.0 + 1e-12):
            raise ParameterError(
                f"point_loads[{i}] position = {x!r}: must lie on the beam, valid range "
                f"[0, {props.length!r}] m"
            )
        loads.append((min(x, props.length), f))
    return loads


def static_displacement(props: BeamProperties,
                        point_loads: Iterable[Sequence[float]]) -> np.ndarray:
    """Static nodal displacement q = K⁻¹ f on the mesh of ``props`` [m, rad].

    A load F at x inside element [x_a, x_b] enters as the consistent nodal load
    f = N(x)ᵀ F. For Hermite beam elements the nodal values of the result are
    exact (the Green's function of EI w'''' is piecewise cubic); between nodes the
    interpolated shape is exact only if the loads sit at nodes. Use
    :func:`static_deflection` for exact values anywhere. Useful as an initial
    condition q(0) of the dynamic model.

    Parameters
    ----------
    props : BeamProperties
    point_loads : iterable of (x, F)
        Positions 0 ≤ x ≤ l [m] and transverse forces F [N] (same sign as w).

    Returns
    -------
    ndarray, shape (2n,)
    """
    loads = _check_loads(props, point_loads)
    nodes = props.nodes
    f_full = np.zeros(2 * nodes.size)
    for x, F in loads:
        e = min(int(np.searchsorted(nodes, x, side="right")) - 1, nodes.size - 2)
        h = nodes[e + 1] - nodes[e]
        f_full[2 * e: 2 * e + 4] += F * shape_functions((x - nodes[e]) / h, h)
    _, K = assemble(props)
    return np.linalg.solve(K, f_full[2:])


def static_deflection(
    props: BeamProperties, point_loads: Iterable[Sequence[float]], x
) -> np.ndarray:
    """Static deflection w(x) [m] of the clamped beam under transverse point loads.

    Computed from the FE stiffness on the mesh of ``props`` refined by a node at
    every load position (so loads may sit anywhere, not only at the nodes of
    ``props``). Cubic Hermite elements are then exact: between loads the true
    deflection is a cubic, which the elements reproduce, so w(x) is exact (to
    round-off) at every x, not only at the nodes.

    Parameters
    ----------
    props : BeamProperties
        Only length, flexural_rigidity and n_elements are used.
    point_loads : iterable of (x, F)
        Positions 0 ≤ x ≤ l [m] and forces F [N].
    x : float or array_like
        Where to evaluate, 0 ≤ x ≤ l [m].

    Returns
    -------
    ndarray or float
        w(x), same shape as ``x``.
    """
    loads = _check_loads(props, point_loads)
    xq = np.asarray(x, dtype=float)
    if np.any(~np.isfinite(xq)) or np.any(xq < 0.0) or np.any(xq > props.length * (1 + 1e-12)):
        raise ParameterError(f"x = {x!r}: evaluation points must lie in [0, {props.length!r}] m")
    nodes = np.unique(np.concatenate([props.nodes, [p for p, _ in loads]]))
    # merge nodes closer than round-off (a load at an existing node)
    keep = np.concatenate([[True], np.diff(nodes) > 1e-12 * props.length])
    nodes = nodes[keep]
    nodes[-1] = props.length
    _, K = _assemble_mesh(nodes, props.flexural_rigidity, 1.0)
    f = np.zeros(2 * nodes.size)
    for p, F in loads:
        f[2 * int(np.argmin(np.abs(nodes - p)))] += F  # loads are at nodes: f = F e_w
    q_full = np.zeros_like(f)
    q_full[2:] = np.linalg.solve(K[2:, 2:], f[2:])
    w = _interpolate(nodes, q_full, np.clip(xq.ravel(), 0.0, props.length))
    return w.reshape(xq.shape) if xq.ndim else float(w[0])


def cantilever_deflection(EI: float, a: float, F: float, x):
    """Closed-form deflection of a clamped–free beam under a point load F at x = a.

    w(x) = F x² (3a − x)/(6 EI) for x ≤ a;  w(x) = F a² (3x − a)/(6 EI) for x > a.

    Parameters
    ----------
    EI : float
        Flexural rigidity [N·m²].
    a : float
        Load position [m].
    F : float
        Force [N].
    x : float or array_like
        Evaluation points [m].
    """
    xa = np.asarray(x, dtype=float)
    w = np.where(xa <= a, F * xa**2 * (3 * a - xa), F * a**2 * (3 * xa - a)) / (6.0 * EI)
    return w if w.ndim else float(w)


# --------------------------------------------------------------------------- rotating beam
def rigid_body_coupling(props: BeamProperties) -> tuple[np.ndarray, float]:
    """Inertia coupling of the hub rotation θm with the elastic DOFs of the rotating beam.

    With the absolute transverse displacement y(x, t) = x θm + w(x, t) and
    w(x, t) = N(x) q(t) (small angles, rotating-frame clamp at the hub), the
    kinetic energy of beam and tip body is::

        T = ½ ∫₀ˡ ρA (x θ̇m + ẇ)² dx + ½ m_tip (l θ̇m + ẇ(l))² + ½ J_tip (θ̇m + ẇ'(l))²
          = ½ J_beam θ̇m² + θ̇m M_rθᵀ q̇ + ½ q̇ᵀ M q̇

    with::

        M_rθ   = ∫₀ˡ ρA x N(x)ᵀ dx + m_tip l e_tip + J_tip e_slope       (shape (2n,))
        J_beam = ∫₀ˡ ρA x² dx + m_tip l² + J_tip = ρA l³/3 + m_tip l² + J_tip

    (e_tip, e_slope: unit vectors of the tip w and w' DOFs; the J_tip terms vanish
    for the default tip_inertia = 0). A full rotating-beam plant with hub
    inertia J_hub and hub torque Γ is then::

        [[J_hub + J_beam, M_rθᵀ],   [θ̈m]   [[0, 0],  [θm]   [Γ]
         [M_rθ,           M    ]] · [q̈ ] + [[0, K]] · [q ] = [0]

    Equivalently M_rθ = M_full[free, :] φ and J_beam = φᵀ M_full φ with φ the nodal
    values (w = x, w' = 1) of the rigid rotation, which Hermite elements represent exactly.

    Returns
    -------
    M_rtheta : ndarray, shape (2n,)
        [kg·m, kg·m²] per DOF (w_j, w'_j).
    J_beam : float
        [kg·m²].
    """
    nodes = props.nodes
    rhoA = props.mass_per_length
    full = np.zeros(2 * nodes.size)
    for e in range(nodes.size - 1):
        h = nodes[e + 1] - nodes[e]
        full[2 * e: 2 * e + 4] += _element_first_moment(rhoA, nodes[e], h)
    m_rt = full[2:].copy()
    m_rt[-2] += props.tip_mass * props.length
    m_rt[-1] += props.tip_inertia
    l = props.length
    j_beam = rhoA * l**3 / 3.0 + props.tip_mass * l**2 + props.tip_inertia
    return m_rt, j_beam


def energy(props: BeamProperties, q, qdot, matrices: tuple[np.ndarray, np.ndarray] | None = None):
    """Mechanical energy E = ½ q̇ᵀ M q̇ + ½ qᵀ K q [J] of the clamped (rotating-frame) beam.

    Parameters
    ----------
    props : BeamProperties
    q, qdot : array_like, shape (2n,) or (2n, k)
        Displacements and velocities; with a second axis, one energy per column.
    matrices : (M, K), optional
        Pre-assembled matrices (avoids re-assembly in loops).

    Returns
    -------
    float or ndarray, shape (k,)
    """
    M, K = assemble(props) if matrices is None else matrices
    q = np.asarray(q, dtype=float)
    v = np.asarray(qdot, dtype=float)
    if q.shape[0] != M.shape[0] or v.shape[0] != M.shape[0]:
        raise ParameterError(
            f"q, qdot: first dimension must be {M.shape[0]} (2·n_elements), got "
            f"{q.shape[0]} and {v.shape[0]}"
        )
    e = (0.5 * np.einsum("i...,ij,j...->...", v, M, v)
         + 0.5 * np.einsum("i...,ij,j...->...", q, K, q))
    return float(e) if np.ndim(e) == 0 else e

