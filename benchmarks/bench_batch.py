"""Batch benchmark: runs per second of paper-scenario variants, batch kernel vs single runs.

Scenario: ``paper-08`` (APIDSMC + DO + fictitious arm, λ = 0.8, T = 1 ms, t_f = 10 s),
N variants with the tip mass, motor inertia and viscous friction drawn within ±5 % of
the nominal (the controller keeps the nominal model), all in one process:

* single-run loop: :func:`flexarm.sim.engine.simulate` per variant (full traces), as a
  user would loop; also the kernel alone per run (``simulate_batch`` of one variant);
* batch: :func:`flexarm.sim.batch.simulate_batch` of N = 1000 and 10000 variants on all
  cores, split into its Python preparation and the compiled kernel, with the lockstep
  kernel (issue 10, :mod:`flexarm.sim._lockstep`) and the per-variant reference kernel in
  the same run (their ratio is the result; wall-clock numbers on a shared machine are
  noisy); and on one thread;
* the same batch with a PD controller (no fictitious arm, no APIDSMC): the plant's share;
* a floating-point operation count per run (counted in the code, see :data:`FLOPS`) and
  the machine's measured flop rate (an FMA loop), to say how close the kernel comes.

Target from issues 4 and 10: ≥ 2000 full paper-loop runs/s on 2 cores, ≥ 5× the
per-variant kernel. This is a plain script: it prints ratios and rates, it never fails a
test suite on wall-clock time. Its last line is one JSON object: ``runs_per_s`` (lockstep
kernel, largest N), ``runs_per_s_reference`` (per-variant kernel, same N, same run),
``ratio``, ``N``, ``threads``, ``flop_fraction`` (of the measured array-FMA rate, the
attainable flop limit) and ``flop_fraction_peak`` (of the nominal peak)::

    python benchmarks/bench_batch.py [--sizes 1000 10000] [--single 50]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

TARGET_RUNS_PER_S = 2000.0

#: floating-point operations (+ − × ÷, each 1; comparisons and abs not counted), counted
#: by reading the code of plant/lumped.py, sim/integrate.py, estimation/fictitious_arm.py,
#: control/apidsmc.py, control/impedance.py, sim/_online_metrics.py (contact mode, the
#: mode of 70 % of the paper run; free motion is a few % cheaper)
FLOPS = {
    # lumped.link_contact_minv (measurement, fict_outputs): l3 (3), k2 (2), dc (3), n1 (7),
    # n2 (8), θ̈t, θ̇c (6), F_e (8), Γ_l (6)
    "link_outputs": 43,
    # lumped.link_outputs_k (RK4 stages, events): the products hoisted out (link_consts,
    # once per sample): dc (2), n1 (6), n2 (7), θ̈t, θ̇c (6), F_e (4), Γ_l (3)
    "link_outputs_k": 28,
    # link_outputs_k + motor_accel with K n u, v n², J n² hoisted (6: v n² θ̇m, Γ_c slip,
    # 3 sums, ÷ J n²)
    "plant_rhs": 28 + 6,
    # 3 rhs (the first stage comes from the previous step's event evaluation) + 3 stages ×
    # 6 states × 2 + final 6 × 7 + h/2, h/6
    "plant_rk4": 3 * 34 + 3 * 6 * 2 + 6 * 7 + 2,
    # events at a step's end: link_outputs_k + the gap/force/stick tests + the motor part
    # of the next step's first stage
    "plant_events": 28 + 3 + 6,
    # fictitious arm, per sub-step: 3 stage evaluations (3 × 28 + ṡ 1), one link evaluation
    # shared by the first stage and the start event (28), the end event (28), θm at the
    # stages (3), 3 stages × 4 × 2, final 4 × 7 + 2, t_a, θm(t_a) (4)
    "fict_substep": 3 * 29 + 28 + 28 + 3 + 3 * 4 * 2 + 4 * 7 + 2 + 4,
    # per sample: link_consts (12), M⁻¹ (25) and sub-step count (25) (cached while λ̂ holds;
    # in contact eq. 24 moves λ̂ every sample, so counted), outputs (43), eq. (24) (3)
    "fict_per_tick": 12 + 25 + 25 + 43 + 3,
    # Blocks II + IV: k_p (8), θd (5), impedance ε̈ (8), a, b, z (17), errors and σ (12),
    # u_PID, u_s, u_n (25), DO and gain updates (27), E (2), impedance RK4 (52)
    "controller": 8 + 5 + 8 + 17 + 12 + 25 + 27 + 2 + 52,
    # measurement (link outputs 43), metrics (20), sample-and-hold and saturation (4)
    "loop": 43 + 20 + 4,
}


def flops_per_tick(nsub: int, fict_sub: float) -> float:
    plant = FLOPS["plant_events"] + nsub * (FLOPS["plant_rk4"] + FLOPS["plant_events"])
    fict = FLOPS["fict_per_tick"] + fict_sub * FLOPS["fict_substep"]
    return plant + fict + FLOPS["controller"] + FLOPS["loop"]


#: 2 FMA pipes × 256 bit = 16 double flops per cycle per core (the lane loops are vectorised
#: 4 doubles wide: the machine reports AVX2 and FMA, no AVX-512); the clock taken as the
#: TSC's nominal 2.6 GHz
PEAK_FLOPS_PER_CYCLE = 16
NOMINAL_GHZ = 2.6


def _machine_flops(threads: int) -> tuple[float, float]:
    """(GFLOP/s of an L1-resident array FMA loop on `threads` cores, GFLOP/s of a dependent
    scalar multiply-add chain on one core: the two ends of what compiled code attains)."""
    from flexarm._jit import njit, prange

    @njit(fastmath=True, parallel=True, cache=False)
    def fma_array(n_rep, out):
        for t in prange(out.shape[0]):
            x = np.full(1024, 1.0 + t * 1e-9)
            for _ in range(n_rep):
                for i in range(1024):
                    x[i] = x[i] * 0.999999 + 1e-7
            out[t] = x.sum()

    @njit(cache=False)
    def chain_scalar(n_rep):
        x = 1.0
        for _ in range(n_rep):
            x = x * 0.999999 + 1e-7
        return x

    out = np.zeros(threads)
    fma_array(10, out)
    n_rep = 200_000
    t0 = time.perf_counter()
    fma_array(n_rep, out)
    vec = 2.0 * 1024 * n_rep * threads / (time.perf_counter() - t0) / 1e9
    chain_scalar(10)
    t0 = time.perf_counter()
    chain_scalar(50_000_000)
    sca = 2.0 * 50_000_000 / (time.perf_counter() - t0) / 1e9
    return vec, sca


def _component_times(s, n: int = 10000) -> tuple[float, float]:
    """(µs per sample of the plant's RK4 + events, µs per sample of Blocks II–IV with the
    fictitious arm), each timed alone in a compiled loop: where the kernel's time goes."""
    from flexarm._jit import njit
    from flexarm.params import InitialState
    from flexarm.plant.layout import NY
    from flexarm.plant.model import compiled, initial_state, plant_vector

    p = plant_vector(s.plant)
    plant = compiled(p)
    controller_step = type(s.controller).step_function

    @njit(cache=False)
    def plant_loop(p, x0, u, T, nsub, n):
        x = x0.copy()
        mode = np.zeros(2, dtype=np.int64)
        plant.initial_mode(x, p, mode)
        mode[1] = 1
        ev_x = np.zeros(0)
        ev_t = np.zeros(4096)
        ev_c = np.zeros(4096, dtype=np.int64)
        n_ev = np.zeros(2, dtype=np.int64)
        for k in range(n):  # u = 1.5 V held: the arm swings into contact and presses on
            n_ev[0] = 0
            plant.advance(x, mode, u, p, k * T, T, nsub, ev_t, ev_c, ev_x, n_ev, 64)
        return x[0]

    @njit(cache=False)
    def ctrl_loop(cp, cs0, T, n):
        cs = cs0.copy()
        out = np.zeros(32)
        y = np.zeros(NY)
        acc = 0.0
        for k in range(n):  # the motor angle ramps to 0.4 rad in 3 s, then stays
            y[0] = 0.4 * min(k * T, 3.0) / 3.0
            acc += controller_step(k, k * T, y, cp, cs, out)
        return acc

    from flexarm.sim.engine import choose_substeps

    x0 = initial_state(p, InitialState())
    T = s.sim.sample_time
    nsub = choose_substeps(p, s.sim)
    cp = s.controller.parameter_vector(s.plant, s.sim)
    cs0 = s.controller.initial_state(s.plant, s.sim)
    plant_loop(p, x0, 1.5, T, nsub, 10)
    ctrl_loop(cp, cs0, T, 10)
    t0 = time.perf_counter()
    plant_loop(p, x0, 1.5, T, nsub, n)
    t_plant = (time.perf_counter() - t0) / n * 1e6
    t0 = time.perf_counter()
    ctrl_loop(cp, cs0, T, n)
    t_ctrl = (time.perf_counter() - t0) / n * 1e6
    return t_plant, t_ctrl


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--single", type=int, default=50, help="single runs in the loop")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    import numba

    from flexarm.control.pd import PDController
    from flexarm.control.trajectory import PaperTrajectory
    from flexarm.estimation.fictitious_arm import fict_matrix_inverse, fict_substeps
    from flexarm.io.scenario import load_scenario
    from flexarm.plant.model import plant_vector
    from flexarm.sim.batch import prepare_batch, run_prepared, simulate_batch
    from flexarm.sim.engine import choose_substeps, simulate

    s = load_scenario("paper-08")
    n_max = max([*args.sizes, args.single])
    rng = np.random.default_rng(np.random.SeedSequence(args.seed))
    plants = []
    for _ in range(n_max):
        f = 1.0 + rng.uniform(-0.05, 0.05, 3)
        mo, li = s.plant.motor, s.plant.link
        plants.append(s.plant.model_copy(update={
            "motor": mo.model_copy(update={"inertia": mo.inertia * f[0],
                                           "viscous_friction": mo.viscous_friction * f[1]}),
            "link": li.model_copy(update={"tip_mass": li.tip_mass * f[2]})}))
    ctrl, sim = s.controller, s.sim
    threads = numba.get_num_threads()
    print(f"scenario: paper-08 (APIDSMC + DO, λ = 0.8, T = 1 ms, t_f = {sim.duration:g} s, "
          f"{sim.n_ticks + 1} samples), variants m, J, v within ±5 %")
    print(f"machine: {os.cpu_count()} cores, numba threads {threads}, threading layer "
          f"{numba.threading_layer() if _warm(simulate_batch, plants, ctrl, sim) else '?'}")

    # single-run loop in the same process
    simulate(plants[0], ctrl, sim)
    t0 = time.perf_counter()
    for pl in plants[: args.single]:
        simulate(pl, ctrl, sim)
    single = args.single / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for pl in plants[: args.single]:
        simulate_batch([pl], ctrl, sim, parallel=False, kernel="reference")
    kernel_single = args.single / (time.perf_counter() - t0)
    print(f"single-run loop (simulate, traces): {single:8.1f} runs/s  "
          f"({1e3 / single:.2f} ms/run)")
    print(f"single-run kernel only (1 thread) : {kernel_single:8.1f} runs/s  "
          f"({1e3 / kernel_single:.2f} ms/run)")

    rates = {}
    rates_ref = {}
    for n in args.sizes:
        t0 = time.perf_counter()
        prep = prepare_batch(plants[:n], ctrl, sim)
        t_prep = time.perf_counter() - t0
        t0 = time.perf_counter()
        ref = run_prepared(prep, kernel="reference")
        t_ref = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = run_prepared(prep, kernel="lockstep")
        t_kern = time.perf_counter() - t0
        ok = int(np.sum(res.status == "completed"))
        same = all(np.array_equal(res.metrics[k], ref.metrics[k], equal_nan=True)
                   for k in res.metrics) and bool(np.all(res.status == ref.status))
        total = n / (t_prep + t_kern)
        rates[n] = n / t_kern
        rates_ref[n] = n / t_ref
        print(f"batch N = {n:5d}: lockstep kernel {n / t_kern:8.1f} runs/s, reference kernel "
              f"{n / t_ref:8.1f} runs/s (same run) → × {t_ref / t_kern:.2f}; "
              f"{'bit for bit equal' if same else 'DIFFERENT'}; {ok}/{n} completed; "
              f"overall with prepare ({t_prep:.2f} s) {total:.1f} runs/s; lockstep × "
              f"{total / single:.2f} the single-run loop, × {n / t_kern / kernel_single:.2f} "
              "the single kernel")
    n1 = min(args.sizes)
    prep = prepare_batch(plants[:n1], ctrl, sim)
    t0 = time.perf_counter()
    run_prepared(prep, threads=1, kernel="lockstep")
    one_thread = n1 / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    run_prepared(prep, threads=1, kernel="reference")
    one_thread_ref = n1 / (time.perf_counter() - t0)
    print(f"batch N = {n1} on 1 thread: lockstep {one_thread:.1f} runs/s, reference "
          f"{one_thread_ref:.1f} runs/s (× {one_thread / one_thread_ref:.2f}); {threads} "
          f"threads give × {rates[n1] / one_thread:.2f} (lockstep)")

    pd_ctrl = PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory())
    simulate_batch(plants[:2], pd_ctrl, sim, kernel="lockstep")
    simulate_batch(plants[:2], pd_ctrl, sim, kernel="reference")
    prep = prepare_batch(plants[:n1], pd_ctrl, sim)
    t0 = time.perf_counter()
    run_prepared(prep, kernel="lockstep")
    pd_rate = n1 / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    run_prepared(prep, kernel="reference")
    pd_ref = n1 / (time.perf_counter() - t0)
    print(f"same batch with a PD controller (the plant's share): lockstep {pd_rate:.1f} runs/s, "
          f"reference {pd_ref:.1f} runs/s (× {pd_rate / pd_ref:.2f})")
    # per lane and sample, lockstep, all threads: with PD ≈ plant + loop; APIDSMC adds the
    # controller (Blocks II–IV per lane, scalar; its fictitious arm in lanes, vectorised)
    us_pd = 1e6 * threads / pd_rate / (sim.n_ticks + 1)
    us_apid = 1e6 * threads / rates[n1] / (sim.n_ticks + 1)
    print(f"lockstep, µs per lane and sample per thread: with PD {us_pd:.3f} (plant sub-steps "
          f"vectorised + loop), with APIDSMC {us_apid:.3f} → the paper controller "
          f"{us_apid - us_pd:.3f} µs = {100 * (us_apid - us_pd) / us_apid:.0f} % of the "
          "lockstep sample")

    p = plant_vector(s.plant)
    nsub = choose_substeps(p, sim)
    pn = p  # the nominal plant is the paper plant
    f_free = fict_substeps(pn, ctrl.initial_contact_ratio, sim.sample_time,
                           fict_matrix_inverse(pn, ctrl.initial_contact_ratio))
    lam_c = s.plant.environment.contact_ratio
    f_cont = fict_substeps(pn, lam_c, sim.sample_time, fict_matrix_inverse(pn, lam_c))
    t_c = 3.0
    fict_sub = (t_c * f_free + (sim.duration - t_c) * f_cont) / sim.duration
    per_tick = flops_per_tick(nsub, fict_sub)
    per_run = per_tick * (sim.n_ticks + 1)
    print(f"flops: plant {nsub} RK4 sub-steps/sample, fictitious arm {f_free} (λ̂ = 0.5) to "
          f"{f_cont} (λ̂ = 0.8) sub-steps → ≈ {per_tick:.0f} flops per sample, "
          f"{per_run / 1e6:.1f} MFLOP per 10-s run")
    t_plant, t_ctrl = _component_times(s)
    t_tick = 1e6 / kernel_single / (sim.n_ticks + 1)
    plant_flops = FLOPS["plant_events"] + nsub * (FLOPS["plant_rk4"] + FLOPS["plant_events"])
    ctrl_flops = per_tick - plant_flops - FLOPS["loop"]
    print(f"where the time goes (one thread, µs per sample): whole loop {t_tick:.3f}; plant "
          f"RK4 + events alone {t_plant:.3f} ({plant_flops:.0f} flops → "
          f"{plant_flops / t_plant / 1e3:.2f} GFLOP/s); controller + fictitious arm alone "
          f"{t_ctrl:.3f} ({ctrl_flops:.0f} flops → {ctrl_flops / t_ctrl / 1e3:.2f} GFLOP/s)")
    vec, sca = _machine_flops(threads)
    peak = PEAK_FLOPS_PER_CYCLE * NOMINAL_GHZ * threads
    best = max(rates.values())
    achieved = best * per_run / 1e9
    print(f"achieved: {achieved:.2f} GFLOP/s at {best:.0f} runs/s on {threads} threads "
          f"({achieved / threads:.2f} GFLOP/s per core)")
    print(f"machine: theoretical peak {peak:.0f} GFLOP/s on {threads} cores "
          f"({PEAK_FLOPS_PER_CYCLE} flops/cycle × {NOMINAL_GHZ} GHz); measured L1 array FMA "
          f"loop {vec:.1f} GFLOP/s on {threads} cores; dependent scalar multiply-add chain "
          f"{sca:.2f} GFLOP/s on one core")
    print(f"  → the kernel runs at {100 * achieved / peak:.1f} % of the theoretical peak, "
          f"{100 * achieved / vec:.0f} % of the array FMA loop, "
          f"{achieved / (sca * threads):.1f}× a dependent scalar chain on every core")
    print(f"  → flop limits for {per_run / 1e6:.1f} MFLOP/run: {peak * 1e9 / per_run:.0f} runs/s "
          f"at the theoretical peak, {vec * 1e9 / per_run:.0f} runs/s at the array FMA rate")
    met = best >= TARGET_RUNS_PER_S
    print(f"target ≥ {TARGET_RUNS_PER_S:g} runs/s on 2 cores: {'MET' if met else 'NOT MET'} "
          f"({best:.0f} runs/s, {best / TARGET_RUNS_PER_S:.1%} of the target)")
    n_big = max(args.sizes)
    print(json.dumps({"runs_per_s": round(rates[n_big], 1),
                      "runs_per_s_reference": round(rates_ref[n_big], 1),
                      "ratio": round(rates[n_big] / rates_ref[n_big], 3), "N": n_big,
                      "threads": threads,
                      "flop_fraction": round(rates[n_big] * per_run / 1e9 / vec, 4),
                      "flop_fraction_peak": round(rates[n_big] * per_run / 1e9 / peak, 4)}))
    return 0


def _warm(simulate_batch, plants, ctrl, sim) -> bool:
    for kernel in ("lockstep", "reference"):  # JIT / cache load
        simulate_batch(plants[:2], ctrl, sim, kernel=kernel)
        simulate_batch(plants[:1], ctrl, sim, parallel=False, kernel=kernel)
    return True


if __name__ == "__main__":
    raise SystemExit(main())
