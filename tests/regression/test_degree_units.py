"""The per-degree rule (spec §1): the paper's degree computation *is* the SI paper preset.

A test-only reference runs the very same kernel on the printed numbers of Tables I/II with
every angle a number in degrees (as the paper computed); the SI run through the `paper`
preset must give the same metrics to 1e-6 relative. A wrong conversion factor anywhere
(m, J, v, c, k_e, v_e × g; η × g²; k_st, φ ÷ g) breaks this.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.analysis.metrics import paper_metrics
from flexarm.control.apidsmc import APIDSMC
from flexarm.control.trajectory import PaperTrajectory
from flexarm.params import (
    PAPER_TABLE,
    EnvironmentParams,
    FrictionParams,
    LinkParams,
    MotorParams,
    PlantParams,
    SimSettings,
    plant_preset,
)
from flexarm.sim.engine import simulate

T = PAPER_TABLE


def degree_plant(lam):
    return PlantParams(
        motor=MotorParams(inertia=T["J"], viscous_friction=T["v"], gear_ratio=T["n"],
                          torque_constant=T["K"], saturation_voltage=T["u_sat"]),
        friction=FrictionParams(coulomb_torque=T["Gamma_c"]),
        link=LinkParams(length=T["l"], tip_mass=T["m"], stiffness=T["c"]),
        environment=EnvironmentParams(stiffness=T["k_e"], damping=T["v_e"],
                                      surface_angle=T["theta_e_deg"], contact_ratio=lam),
    )


def degree_controller(plant, observer):
    return APIDSMC(nominal=plant, observer=observer, trajectory=PaperTrajectory(scale=1.0),
                   impedance_angle=T["theta_d_deg"], eta1=T["eta1"], eta2=T["eta2"],
                   eta3=T["eta3"], k_st=T["k_st"], boundary_layer=T["phi"])


@pytest.mark.parametrize("lam,observer", [(0.8, True), (0.7, False)])
def test_degree_computation_equals_si_preset(lam, observer):
    settings = SimSettings(duration=10.0, divergence_angle=1e4)
    si_plant = plant_preset("paper", contact_ratio=lam)
    si = simulate(si_plant, APIDSMC(nominal=si_plant, observer=observer), settings)
    deg_plant = degree_plant(lam)
    deg = simulate(deg_plant, degree_controller(deg_plant, observer), settings)
    assert si.status == deg.status == "completed"
    assert si.substeps == deg.substeps  # rates are unit-free
    # signals: angles differ by exactly g, forces/torques/voltages are equal
    np.testing.assert_allclose(np.degrees(si["tip_angle"]), deg["tip_angle"], rtol=1e-6,
                               atol=1e-6 * 30)
    np.testing.assert_allclose(si["contact_force"], deg["contact_force"], rtol=1e-6, atol=1e-6 * 20)
    np.testing.assert_allclose(si["command_voltage"], deg["command_voltage"], rtol=1e-6,
                               atol=1e-6 * 10)
    m_si = paper_metrics(si)
    # the degree run's angles are already degrees, so its "e_p_deg" is converted once more
    m_deg = paper_metrics(deg)
    assert m_si.e_p_deg == pytest.approx(m_deg.e_p_deg / math.degrees(1.0), rel=1e-6)
    assert m_si.e_f_N == pytest.approx(m_deg.e_f_N, rel=1e-6)
    assert m_si.rmsv_V == pytest.approx(m_deg.rmsv_V, rel=1e-6)
    assert m_si.force_final_N == pytest.approx(m_deg.force_final_N, rel=1e-6)
    assert m_si.lambda_hat_final == pytest.approx(m_deg.lambda_hat_final, rel=1e-6)
