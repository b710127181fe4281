"""Flat-array layout shared by the compiled kernel and the checking path.

The compiled core sees only float64/int64 arrays of SI numbers; this module is
the single place that says which slot holds what.
"""

# ---- plant parameter vector p (float64)
P_KIND = 0  # the link model's KIND code (flexarm.plant.registry: 0–99 flexarm's, others ≥ 100)
P_J = 1  # motor-side inertia J [kg m²]
P_V = 2  # motor-side viscous friction v [N m s/rad]
P_N = 3  # gear ratio n
P_K = 4  # torque constant K [N m/V]
P_USAT = 5  # saturation voltage [V]
P_GC = 6  # Coulomb torque Γ_c, load side [N m]
P_STICK_LAW = 7  # 0 = Karnopp (|K n u − Γ_l| ≤ Γ_c), 1 = eq. (19) literal (|K n u| ≤ Γ_c)
P_L = 8  # link length l [m]
P_M = 9  # tip mass m [kg]
P_C = 10  # rotational stiffness c [N m/rad]
P_TAU = 11  # Kelvin–Voigt time constant τ [s] (0 = off)
P_KE = 12  # environment stiffness k_e [N/m]
P_VE = 13  # environment damping v_e [N s/m]
P_THE = 14  # surface angle θe [rad]
P_LAM = 15  # contact ratio λ
P_BILATERAL = 16  # 1 = bilateral (glued) contact
# derived (filled by plant_array; never set by hand): M⁻¹ of eq. (13) in contact
P_MI11 = 17
P_MI12 = 18
P_MI21 = 19
P_MI22 = 20
NP = 21

# the built-in models' kind codes (each model declares its own as KIND; another package's
# model needs no line here, flexarm.plant.registry checks that no two codes clash)
PLANT_LUMPED = 0  # lumped flexible link: plant/lumped.py
PLANT_INTEGRATOR = 1  # integrator test plant (ẋ = u): plant/integrator.py
PLANT_BEAM = 2  # distributed-mass beam: plant/beam_plant.py (own state layout and p tail)

# ---- beam plant tail (PLANT_BEAM only): p[NP + B_*], after the NP common slots.
# Primary (set from BeamModelParams): B_RHOA … B_STATIC. Derived (plant/beam_plant.py
# with_derived): the rest, then NB_ARRAYS arrays of length r = p[NP + B_NR], array j at
# p[NP + NBH + j·r : NP + NBH + (j+1)·r].
B_RHOA = 0  # ρA, mass per length [kg/m]
B_NEL = 1  # finite elements along the link
B_NMODES = 2  # clamped modes kept
B_ZETA = 3  # modal damping ratio ζ of every kept coordinate [-]
B_STATIC = 4  # 1 = static-correction vector of the contact load added to the basis
B_NR = 5  # r, number of modal coordinates (derived)
B_JB = 6  # J_beam = ρA l³/3 + m l², rigid inertia of beam + tip mass about the hub [kg m²]
B_JEFF = 7  # J_beam − bᵀb, hub-side residual inertia of the reduced beam [kg m²]
B_XC = 8  # contact position λl [m]
B_EI = 9  # flexural rigidity EI = c l/3 [N m²]
NBH = 10
# the arrays (mass-normalised modal coordinates η_i)
BA_W2 = 0  # ω_i² [1/s²]
BA_DAMP = 1  # modal damping coefficient 2ζω_i + τω_i² [1/s]
BA_B = 2  # b_i = φ_iᵀ M_rθ, hub coupling [kg^½ m]
BA_PHIC = 3  # φ_i(λl), deflection at the contact point [m/kg^½]
BA_PHIT = 4  # φ_i(l), deflection at the tip [m/kg^½]
BA_GAUGE = 5  # −EI φ_i''(0), root bending moment (strain gauge) per η_i
BA_TIP0 = 6  # η_i of the static tip-load shape with unit tip-angle deflection
NB_ARRAYS = 7

# ---- plant state vector x (float64)
X_THM = 0  # θm, motor (load-side) angle [rad]
X_DTHM = 1  # θ̇m [rad/s]
X_THT = 2  # θt, tip angle [rad]
X_DTHT = 3  # θ̇t [rad/s]
X_THC = 4  # θc, contact-point angle [rad] (free-shape value in free motion)
X_S = 5  # surface deflection θs − θe [rad] (relaxes after separation)
NX = 6  # lumped and integrator plants; the beam's size is model.state_size(p)
# beam state (plant/beam_plant.py): θm, θ̇m, η_1..η_r, η̇_1..η̇_r, s  → 2r + 3 slots

# ---- mode vector (int64)
MODE_CONTACT = 0  # 0 free, 1 in contact
MODE_SLIP = 1  # 0 stuck, +1 / −1 slipping forwards / backwards
NMODE = 2

# ---- event codes (also the index in the event-function vector)
EV_CONTACT = 0  # contact starts (gap closes)
EV_SEPARATION = 1  # unilateral contact ends (F_e reaches 0)
EV_STOP = 2  # slipping motor reaches zero speed
EV_BREAKAWAY = 3  # stuck motor starts to slip
NEV = 4
EVENT_NAMES = ("contact", "separation", "stop", "breakaway")

# ---- measurement vector handed to a controller at each tick (true values)
Y_THM, Y_DTHM, Y_THT, Y_DTHT, Y_THC, Y_DTHC, Y_FE, Y_GL, Y_CONTACT, Y_SLIP = range(10)
NY = 10
#: the measurement vector by name and unit (index = Y_*), what a controller can declare
MEASUREMENTS = (("motor_angle", "rad"), ("motor_rate", "rad/s"), ("tip_angle", "rad"),
                ("tip_rate", "rad/s"), ("contact_angle", "rad"), ("contact_rate", "rad/s"),
                ("contact_force", "N"), ("coupling_torque", "N m"), ("contact", "1"),
                ("slip", "1"))


#: the slots every link model shares: (slot, PlantParams section, field[, codes of a choice])
COMMON_SLOTS = (
    (P_J, "motor", "inertia"),
    (P_V, "motor", "viscous_friction"),
    (P_N, "motor", "gear_ratio"),
    (P_K, "motor", "torque_constant"),
    (P_USAT, "motor", "saturation_voltage"),
    (P_GC, "friction", "coulomb_torque"),
    (P_STICK_LAW, "friction", "law", {"karnopp": 0.0, "eq19": 1.0}),
    (P_L, "link", "length"),
    (P_M, "link", "tip_mass"),
    (P_C, "link", "stiffness"),
    (P_TAU, "link", "damping_time"),  # derived from the damping ratio: written, never read
    (P_KE, "environment", "stiffness"),
    (P_VE, "environment", "damping"),
    (P_THE, "environment", "surface_angle"),
    (P_LAM, "environment", "contact_ratio"),
    (P_BILATERAL, "environment", "contact_law", {"unilateral": 0.0, "bilateral": 1.0}),
)
_DERIVED_FIELDS = {"damping_time"}


def fill_common_slots(p, plant) -> None:
    """Write the slots every link model shares (:data:`COMMON_SLOTS`) into p.

    ``plant`` is a validated :class:`~flexarm.params.PlantParams`; the kind slot and the
    model's own slots are the caller's.
    """
    for slot, section, name, *codes in COMMON_SLOTS:
        value = getattr(getattr(plant, section), name)
        p[slot] = codes[0][value] if codes else value


def read_common_slots(p, plant):
    """The inverse of :func:`fill_common_slots`: ``plant`` (a PlantParams) with its motor,
    friction, link and environment fields replaced by the values in p (validated again;
    derived fields such as τ are kept)."""
    sections: dict = {}
    for slot, section, name, *codes in COMMON_SLOTS:
        if name in _DERIVED_FIELDS:
            continue
        value = float(p[slot])
        if codes:
            value = {code: choice for choice, code in codes[0].items()}[value]
        sections.setdefault(section, getattr(plant, section).model_dump())[name] = value
    return plant.replace(**sections)
