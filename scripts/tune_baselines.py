"""How the baseline controllers' defaults were chosen: grid searches on paper-08's design.

Each baseline is tuned on the scenario's design plant (the controller's model is the plant)
by the paper's own criteria, eq. (54): the cost is e_p + e_f (e_p alone for a free-motion
loop, e_f alone for a force loop). With ideal, noise-free sensors some gains improve up to
the edge of any grid, so a point must also work with a realistic measurement: θm from a
4096-line quadrature encoder on the motor shaft (quantum 2π/(4·4096·n) at the gear output),
θ̇m by differencing, one sample of computation delay. A point is feasible when both runs
(ideal, realistic) complete with at most 10 % of the run at ±u_sat; the cost of a point is
the larger of its two costs (good in the paper's ideal setting *and* with real sensors).
Run it with ``python scripts/tune_baselines.py`` (about a minute; prints the best points).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from flexarm.control.explicit_force import ExplicitForce
from flexarm.control.rigid_impedance import RigidImpedance
from flexarm.io.scenario import load_scenario
from flexarm.params import SensorParams
from flexarm.sim.batch import simulate_batch


def realistic(s) -> SensorParams:
    n = s.plant.motor.gear_ratio
    return SensorParams(encoder_resolution=2 * math.pi / (4 * 4096 * n), velocity="difference",
                        computation_delay=True)


def best(s, controllers, cost_keys, labels):
    """The feasible point of least cost (printed with the runners-up)."""
    costs = []
    ok = np.ones(len(controllers), dtype=bool)
    for sensors in (SensorParams(), realistic(s)):
        r = simulate_batch([s.plant] * len(controllers), controllers, s.sim,
                           sensors=[sensors] * len(controllers),
                           metric_windows=(s.metrics.t_c, s.metrics.t_p))
        m = r.metrics
        costs.append(sum(np.asarray(m[k], float) for k in cost_keys))
        ok &= (r.status == "completed") & (m["time_saturated_s"] <= 0.1 * s.sim.duration)
    cost = np.where(ok, np.maximum(*costs), np.inf)
    cost = np.where(np.isfinite(cost), cost, np.inf)
    for i in np.argsort(cost)[:4]:
        print(f"  {labels[i]}: cost {cost[i]:.4f} (ideal {costs[0][i]:.4f}, "
              f"realistic {costs[1][i]:.4f})")
    return labels[int(np.argmin(cost))]


def main():
    s = load_scenario("paper-08")
    F_d = s.controller.desired_force
    print("rigid-impedance, inner loop (its job: tracking; the force is eq. 23's): ω, ζ")
    grid = list(itertools.product((2.0, 3.0, 5.0, 10.0, 20.0, 40.0), (0.7, 1.0)))
    w, z = best(s, [RigidImpedance.for_plant(s.nominal, desired_force=F_d, bandwidth=w,
                                             damping=z) for w, z in grid],
                ("e_p_deg",), grid)
    print(f"rigid-impedance: chosen ω = {w}, ζ = {z}")
    print("explicit-force, free motion: k_p [V/rad], k_d [V s/rad]")
    grid = [(kp, kp * r) for kp in (200.0, 400.0, 800.0, 1600.0, 3200.0)
            for r in (0.05, 0.1, 0.2)]
    kp, kd = best(s, [ExplicitForce(desired_force=F_d, kp=kp, kd=kd) for kp, kd in grid],
                  ("e_p_deg",), grid)
    print("explicit-force, contact: k_f [V/N], k_i [V/(N s)], k_v [V s/rad]")
    grid = list(itertools.product((0.05, 0.1, 0.2, 0.5, 1.0, 2.0), (0.5, 1.0, 2.0, 5.0, 10.0),
                                  (0.0, 1.0, 2.0, 5.0, 10.0)))
    kf, ki, kv = best(s, [ExplicitForce(desired_force=F_d, kp=kp, kd=kd, kf=kf, ki=ki, kv=kv)
                          for kf, ki, kv in grid], ("e_f_N",), grid)
    print(f"explicit-force: chosen k_p = {kp}, k_d = {kd}, k_f = {kf}, k_i = {ki}, k_v = {kv}")


if __name__ == "__main__":
    main()
