"""Energy never rises with zero input, over random plants (hypothesis).

With u = 0 the only sources are the initial deflection and rates; viscous friction,
Coulomb friction, the surface damper and Kelvin–Voigt damping only dissipate. The state
comes straight from the compiled advance of the link model's hooks, through contact,
separation, stop and break-away events.
"""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexarm.params import InitialState, plant_preset
from flexarm.plant.lumped import mechanical_energy
from flexarm.plant.model import compiled, initial_state, plant_vector


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lam=st.floats(0.3, 0.95), mass=st.floats(0.05, 1.0), coulomb=st.floats(0.0, 2.0),
       viscous=st.floats(1e-4, 0.02), surface=st.floats(-0.02, 0.06),
       tip=st.floats(-0.05, 0.1), rate=st.floats(-1.0, 1.0),
       law=st.sampled_from(["unilateral", "bilateral"]), kv=st.booleans())
def test_energy_never_rises_with_zero_input(lam, mass, coulomb, viscous, surface, tip, rate,
                                            law, kv):
    base = plant_preset("paper", contact_ratio=lam)
    plant = base.replace(
        motor=dict(base.motor.model_dump(), viscous_friction=viscous),
        friction={"coulomb_torque": coulomb, "law": "karnopp"},
        link=dict(base.link.model_dump(), tip_mass=mass, kelvin_voigt=kv),
        environment=dict(base.environment.model_dump(), surface_angle=surface,
                         contact_law=law))
    p = plant_vector(plant)
    adv = compiled(p)
    x = initial_state(p, InitialState(motor_rate=rate, tip_angle=tip))
    mode = np.zeros(2, dtype=np.int64)
    adv.initial_mode(x, p, mode)
    ev_t, ev_code, n_ev = np.zeros(64), np.zeros(64, dtype=np.int64), np.zeros(2, np.int64)
    e_prev = mechanical_energy(x, mode, p)
    e0 = e_prev
    for k in range(300):
        n_ev[0] = 0
        assert adv.advance(x, mode, 0.0, p, k * 1e-3, 1e-3, 8, ev_t, ev_code, np.zeros(0),
                           n_ev, 60) == 0
        e = mechanical_energy(x, mode, p)
        assert e <= e_prev + 1e-12 * max(e0, 1e-12), (k, e, e_prev, mode)
        e_prev = e
