"""Physical and simulation parameters, in SI units, validated once at the edge.

Every object here is frozen and strict: unknown fields, wrong types, NaN/inf and
out-of-range values raise :class:`flexarm.errors.ParameterError` naming the field,
the value and the valid range.

Two plant presets are provided (see :func:`plant_preset`):

``paper``
    Tables I and II of the paper *as the paper computed with them*: every angle a
    number in degrees. Because the equations are homogeneous in the angles, that
    computation is exactly an SI system whose coefficients are the printed numbers
    converted by the per-degree rule of spec §1 (:func:`per_degree_to_si`).
``table1_si``
    Table I read literally in SI (a light arm: c = 2.51 N·m/rad, m = 43.71 g).
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from ._validation import Frozen
from .errors import ParameterError
from .plant import registry as link_models

#: Degrees per radian, g = 180/π: the factor of the per-degree rule (spec §1).
DEG_PER_RAD = 180.0 / math.pi


# --------------------------------------------------------------------------- plant
class MotorParams(Frozen):
    """DC motor + reduction gear + current servo-amplifier, eqs. (15)–(18).

    ``K n u_sat = J n² θ̈m + v n² θ̇m + Γ_F + Γ_l`` with u_sat = clip(u, ±saturation_voltage).
    Inertia and viscous friction are motor-side quantities, as in Table I.
    """

    inertia: float = Field(gt=0, description="J, motor + gear inertia, motor side [kg·m²]")
    viscous_friction: float = Field(gt=0, description="v, viscous friction, motor side [N·m·s/rad]")
    gear_ratio: float = Field(gt=0, description="n, reduction ratio [-]")
    torque_constant: float = Field(gt=0, description="K = k_m k_a, motor torque per volt [N·m/V]")
    saturation_voltage: float = Field(gt=0, description="u_sat, servo-amplifier limit [V]")


class FrictionParams(Frozen):
    """Coulomb friction with stiction, load side (eq. 19).

    ``law="karnopp"`` (default): the motor sticks while |K n u − Γ_l| ≤ Γ_c.
    ``law="eq19"``: the paper's literal stick test |K n u| ≤ Γ_c, ignoring Γ_l.
    """

    coulomb_torque: float = Field(ge=0, description="Γ_c, Coulomb/stiction level, load side [N·m]")
    law: Literal["karnopp", "eq19"] = "karnopp"


class LinkParams(Frozen):
    """Massless flexible link with a tip mass (lumped-mass model, eqs. (9)–(14))."""

    length: float = Field(gt=0, description="l, link length [m]")
    tip_mass: float = Field(gt=0, description="m, tip (payload) mass [kg]")
    stiffness: float = Field(gt=0, description="c = 3EI/l, rotational stiffness [N·m/rad]")
    damping_ratio: float = Field(0.0458, ge=0, lt=1, description="ξ, structural damping ratio [-]")
    kelvin_voigt: bool = Field(
        False, description="apply Kelvin–Voigt damping c → c(1 + τ d/dt), τ = 2ξ√(m l²/c)"
    )

    @property
    def damping_time(self) -> float:
        """τ = 2ξ√(m l²/c) when Kelvin–Voigt damping is on, else 0 [s]."""
        if not self.kelvin_voigt:
            return 0.0
        return 2.0 * self.damping_ratio * math.sqrt(self.tip_mass * self.length**2 / self.stiffness)


class EnvironmentParams(Frozen):
    """Spring–damper surface touched at the point λl of the link, eqs. (2)–(4).

    F_e = k_e λl(θc − θe) + v_e λl θ̇c is the force *on* the environment (positive
    when pressing). The surface lies on the positive side: contact starts when θc
    reaches θe from below.
    """

    stiffness: float = Field(gt=0, description="k_e, surface stiffness [N/m]")
    damping: float = Field(gt=0, description="v_e, surface damping [N·s/m]")
    surface_angle: float = Field(description="θe, rest angle of the surface [rad]")
    contact_ratio: float = Field(gt=0, le=1, description="λ, contact point as fraction of l [-]")
    contact_law: Literal["unilateral", "bilateral"] = Field(
        "unilateral", description="unilateral: separates when F_e would be < 0; bilateral: glued"
    )

    @property
    def relaxation_time(self) -> float:
        """v_e/k_e: time constant of the surface returning to θe after separation [s]."""
        return self.damping / self.stiffness


class BeamModelParams(Frozen):
    """The distributed-mass Euler–Bernoulli link (used when ``link_model = "beam"``).

    Flexural rigidity EI = c·l/3 comes from :attr:`LinkParams.stiffness`, so both
    link models share the static stiffness of the tip (and the lumped model's static
    shapes). Finite elements (cubic Hermite) reduced to the first ``n_modes`` clamped
    modes, plus (``static_correction``) the static shape of a point load at the contact
    point λl, so that static contact deflections do not depend on the truncation.
    Damping: ``modal_damping`` ζ on every kept coordinate, and Kelvin–Voigt C = τK when
    :attr:`LinkParams.kelvin_voigt` is on (the same τ as the lumped link). See
    :mod:`flexarm.plant.beam_plant`.
    """

    mass_per_length: float = Field(gt=0, description="ρA of the beam [kg/m]")
    n_elements: int = Field(10, ge=1, le=200, description="finite elements along the link")
    n_modes: int = Field(3, ge=1, le=20, description="clamped modes kept (≤ 2·n_elements)")
    modal_damping: float = Field(0.0, ge=0, lt=1, description="ζ of every kept mode [-]")
    static_correction: bool = Field(
        True, description="add the static shape of a load at λl to the modal basis")

    @model_validator(mode="after")
    def _modes_fit(self):
        if self.n_modes > 2 * self.n_elements:
            raise ValueError(
                f"n_modes = {self.n_modes!r}: the FE beam has 2·n_elements = "
                f"{2 * self.n_elements} DOFs (valid range [1, {2 * self.n_elements}]); "
                "increase n_elements")
        return self


class PlantParams(Frozen):
    """Block I: actuator, friction, link and environment.

    ``link_model = "lumped"`` (default) is the paper's massless link with a tip mass;
    it needs 0 < λ < 1. ``"beam"`` is the distributed-mass beam of ``beam``, which also
    takes contact at the tip (λ = 1). Any other registered name is another package's
    model (:mod:`flexarm.plant.registry`, entry-point group ``flexarm.link_models``).
    """

    motor: MotorParams
    friction: FrictionParams
    link: LinkParams
    environment: EnvironmentParams
    link_model: str = Field("lumped", description="the link model's registered name")
    beam: BeamModelParams | None = None

    @field_validator("link_model")
    @classmethod
    def _registered(cls, name: str) -> str:
        if not link_models.is_registered(name):
            raise ValueError(link_models.choices())
        return name

    @model_validator(mode="after")
    def _model_fits(self):
        lam = self.environment.contact_ratio
        if self.link_model == "lumped" and not lam < 1.0:
            raise ValueError(
                f"environment.contact_ratio = {lam!r}: the lumped intermediate-contact model "
                "needs 0 < λ < 1 (det M = m l² v_e λ³(λ−1)²(λ−4) vanishes at λ = 1); for contact "
                "at the tip use link_model = \"beam\" (the distributed-mass beam plant)")
        if self.link_model == "beam" and self.beam is None:
            raise ValueError("link_model = 'beam' needs the beam section (BeamModelParams)")
        return self


class InitialState(Frozen):
    """Initial plant state (free motion)."""

    motor_angle: float = Field(0.0, description="θm(0) [rad]")
    motor_rate: float = Field(0.0, description="θ̇m(0) [rad/s]")
    tip_angle: float = Field(0.0, description="θt(0) [rad]")
    tip_rate: float = Field(0.0, description="θ̇t(0) [rad/s]")


class SimSettings(Frozen):
    """Sampling and integration settings of the closed-loop engine."""

    sample_time: float = Field(1e-3, gt=0, le=1.0, description="T, controller period [s]")
    duration: float = Field(10.0, gt=0, le=1e5, description="t_f, simulated time [s]")
    substeps: int | None = Field(
        None, ge=1, le=10000, description="RK4 sub-steps per sample; None chooses from stiffness"
    )
    step_stiffness: float = Field(
        0.25, gt=0, le=2.0, description="auto sub-steps keep h·|fastest eigenvalue| below this"
    )
    divergence_angle: float = Field(
        100.0, gt=0, description="|angle| beyond which a run is declared diverged [rad]"
    )
    max_events_per_tick: int = Field(64, ge=1, le=100000)
    log_every: int = Field(
        1, ge=1, description="the trace keeps every k-th sample (t = 0, kT, 2kT, …); the "
        "metrics are still accumulated over every sample")

    @model_validator(mode="after")
    def _whole_ticks(self):
        n = self.duration / self.sample_time
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ValueError(
                f"duration = {self.duration!r} is not a whole number of samples of "
                f"sample_time = {self.sample_time!r} (ratio {n!r})"
            )
        return self

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration / self.sample_time))

    @property
    def n_logged(self) -> int:
        """Samples a trace keeps: t = 0, kT, 2kT, … ≤ t_f with k = ``log_every``."""
        return self.n_ticks // self.log_every + 1


# --------------------------------------------------------------------------- presets
#: Table I (plant) and Table II (controller) exactly as printed, plus the spec's
#: defaults for what the paper leaves open. All angle-bearing numbers are per degree.
PAPER_TABLE: dict[str, float] = {
    # Table I — flexible arm
    "l": 0.98,  # m
    "m": 43.71e-3,  # tip mass
    "c": 2.51,  # rotational stiffness (printed; 3EI/l = 2.503)
    "xi": 0.0458,
    "rhoA": 1800.0 * math.pi * (2.8e-3) ** 2 / 4.0,  # density × area (diameter 2.8 mm) [kg/m]
    # Table I — motor-gear set
    "J": 6.87e-5,
    "v": 1.041e-3,
    "n": 50.0,
    "K": 0.21,
    "u_sat": 10.0,
    # Table I — environment
    "k_e": 100.0,
    "v_e": 1.0,
    # Table II — APIDSMC + DO
    "k0": 2.0,
    "k1": 2.5,
    "KP0": 1.0,
    "KI0": 1.0,
    "KD0": 1.0,
    "eta1": 6.6,
    "eta2": 0.001,
    "eta3": 0.5,
    "k_s": 0.1,
    "k_st": 0.1,
    "dp_dsigma": 4.5,
    # not given by the paper: spec defaults (§2–§5)
    "Gamma_c": 1.0,  # N·m, load side
    "phi": 0.1,  # boundary layer of sat(), deg/s
    "alpha": 2e-4,  # eq. (24) learning rate per 1 ms sample
    "theta_e_deg": 25.0,
    "theta_d_deg": 30.0,
    "F_d": 20.0,
}

#: How each printed number scales from the paper's degree computation to SI (spec §1).
_PER_DEGREE_POWER: dict[str, int] = {
    "m": 1, "J": 1, "v": 1, "c": 1, "k_e": 1, "v_e": 1, "rhoA": 1,
    "eta1": 2, "eta2": 2, "eta3": 2,
    "k_st": -1, "phi": -1,
}


def per_degree_to_si(printed: dict[str, float]) -> dict[str, float]:
    """Convert the paper's per-degree numbers to the SI arm they describe (spec §1).

    With g = 180/π: m, J, v, c, k_e, v_e are × g; η1..η3 × g²; k_st and φ ÷ g;
    every other number (K, n, l, u_sat, Γ_c, F_d, k_0, k_1, k_s, ∂p/∂σ, gains, α)
    is unchanged. Angles given in degrees (keys ending ``_deg``) become radians
    under the same key without the suffix.
    """
    si: dict[str, float] = {}
    for key, value in printed.items():
        if key.endswith("_deg"):
            si[key[: -len("_deg")]] = math.radians(value)
        else:
            si[key] = value * DEG_PER_RAD ** _PER_DEGREE_POWER.get(key, 0)
    return si


def _plant_from_table(t: dict[str, float], link_model: str = "lumped",
                      **environment) -> PlantParams:
    return PlantParams(
        link_model=link_model,
        beam=BeamModelParams(mass_per_length=t["rhoA"]),
        motor=MotorParams(
            inertia=t["J"], viscous_friction=t["v"], gear_ratio=t["n"],
            torque_constant=t["K"], saturation_voltage=t["u_sat"],
        ),
        friction=FrictionParams(coulomb_torque=t["Gamma_c"]),
        link=LinkParams(length=t["l"], tip_mass=t["m"], stiffness=t["c"], damping_ratio=t["xi"]),
        environment=EnvironmentParams(
            stiffness=t["k_e"], damping=t["v_e"], surface_angle=t["theta_e"], **environment
        ),
    )


PRESETS = ("paper", "table1_si")


def preset_table(name: str) -> dict[str, float]:
    """The SI numbers of a preset (plant and controller), keyed as in :data:`PAPER_TABLE`."""
    if name == "paper":
        return per_degree_to_si(PAPER_TABLE)
    if name == "table1_si":
        t = dict(PAPER_TABLE)
        t["theta_e"] = math.radians(t.pop("theta_e_deg"))
        t["theta_d"] = math.radians(t.pop("theta_d_deg"))
        # Γ_c and F_d scaled so the literal light arm sees the same angles (spec §1)
        t["Gamma_c"] = PAPER_TABLE["Gamma_c"] / DEG_PER_RAD
        t["F_d"] = PAPER_TABLE["F_d"] / DEG_PER_RAD
        return t
    raise ParameterError(f"preset = {name!r}: unknown preset; valid presets are {list(PRESETS)}")


def plant_preset(name: str = "paper", *, contact_ratio: float = 0.8, link_model: str = "lumped",
                 **environment) -> PlantParams:
    """Plant parameters of a named preset (``paper`` or ``table1_si``)."""
    return _plant_from_table(preset_table(name), link_model=link_model,
                             contact_ratio=contact_ratio, **environment)


class SensorParams(Frozen):
    """Sensing and actuation realism; the default is the paper's ideal measurement.

    Only what a real arm measures is corrupted: the motor angle θm (encoder), its rate
    and the coupling torque Γ_l (strain gauge at the root). The delay, when on, holds
    u_k on [t_{k+1}, t_{k+2}) (u = 0 during the first sample).
    """

    encoder_resolution: float = Field(0.0, ge=0, description="θm quantum [rad] (0: exact)")
    velocity: Literal["true", "difference"] = Field(
        "true", description="θ̇m: true rate, or backward difference of the measured angle")
    torque_noise_std: float = Field(0.0, ge=0, description="white noise on Γ_l, std [N·m]")
    torque_offset: float = Field(0.0, description="constant offset on Γ_l [N·m]")
    computation_delay: bool = Field(False, description="one-sample computation delay")
    seed: int = Field(0, ge=0, description="seed of the torque noise (numpy SeedSequence)")

    @property
    def ideal(self) -> bool:
        """No corruption at all (the seed matters only with torque noise)."""
        return self.model_copy(update={"seed": 0}) == SensorParams()
