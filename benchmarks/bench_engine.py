"""Engine benchmark: compiled kernel vs the SciPy checking path.

Scenario: the paper preset (λ = 0.8), PaperTrajectory (eq. 56), PD on the motor
angle with k_p = 200 V/rad, k_d = 20 V·s/rad, T = 1 ms, 10 s simulated — the arm
touches the surface at t ≈ 3.07 s, separates, re-contacts, and the motor sticks and
slips after 4.5 s, so every event kind is exercised.

* compiled path: one warm-up run (JIT / cache load), then the median of N runs;
* checking path: one full 10-s run (no extrapolation).

A second case times the whole paper loop (scenario ``paper-08``: fictitious arm,
target impedance, APIDSMC with disturbance observer, all inside the kernel) the same way.

Targets: PD compiled ≤ 5 ms per 10-s run, and each case compiled at least 200× faster
than the checking path (ratios measured in the same process, so machine load cancels). Run with::

    python benchmarks/bench_engine.py [--runs N]

``--baseline-src DIR`` also times the paper-08 loop of another flexarm source tree (e.g.
``git worktree add /tmp/old <commit>`` then ``--baseline-src /tmp/old/src``) in a
subprocess started by this run, interleaved with this tree's, and prints both per-run
times and their ratio (target: this tree's paper-08 run ≤ 4 ms and no slower than before).

This is a plain script: it prints, it never fails a test suite on wall-clock time.
"""

from __future__ import annotations

import argparse
import statistics
import time

from flexarm.control.pd import PDController
from flexarm.control.trajectory import PaperTrajectory
from flexarm.io.scenario import load_scenario
from flexarm.params import SimSettings, plant_preset
from flexarm.sim.engine import simulate

TARGET_COMPILED_S = 5e-3
TARGET_RATIO = 200.0


def _time_case(label, plant, controller, settings, runs):
    """Median compiled time over ``runs`` runs and one full checking run of the same loop."""
    warm = simulate(plant, controller, settings, method="compiled").raise_for_status()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        simulate(plant, controller, settings, method="compiled")
        times.append(time.perf_counter() - t0)
    t_compiled = statistics.median(times)

    t0 = time.perf_counter()
    chk = simulate(plant, controller, settings, method="checking").raise_for_status()
    t_checking = time.perf_counter() - t0
    ratio = t_checking / t_compiled
    print(f"{label}: {settings.duration:g} s simulated, {warm.substeps} RK4 sub-steps/sample")
    print(f"  events: compiled {len(warm.events)}, checking {len(chk.events)}; "
          f"first contact at {warm.contact_time:.6f} s (checking {chk.contact_time:.6f} s)")
    print(f"  compiled path : median {t_compiled * 1e3:8.3f} ms per run over {runs} runs "
          f"(min {min(times) * 1e3:.3f} ms, max {max(times) * 1e3:.3f} ms)")
    print(f"  checking path : {t_checking * 1e3:8.1f} ms for one full run (not scaled)")
    print(f"  ratio checking/compiled: {ratio:,.0f}x")
    return t_compiled, ratio


_PAPER08_TIMER = """
import statistics, sys, time
from flexarm.io.scenario import load_scenario
from flexarm.sim.engine import simulate
s = load_scenario("paper-08")
simulate(s.plant, s.controller, s.sim)
times = []
for _ in range(int(sys.argv[1])):
    t0 = time.perf_counter()
    simulate(s.plant, s.controller, s.sim)
    times.append(time.perf_counter() - t0)
print(statistics.median(times))
"""


def _paper08_time(src: str | None, runs: int) -> float:
    """Median seconds per paper-08 10-s run of the flexarm in ``src`` (None: this one)."""
    import os
    import subprocess
    import sys

    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", _PAPER08_TIMER, str(runs)], env=env,
                         capture_output=True, text=True, check=True).stdout
    return float(out.split()[-1])


def compare_with_baseline(src: str, runs: int, rounds: int = 3) -> None:
    """This tree's paper-08 time per run beside the baseline tree's, interleaved."""
    ours, theirs = [], []
    for _ in range(rounds):
        theirs.append(_paper08_time(src, runs))
        ours.append(_paper08_time(None, runs))
    t_ours, t_base = min(ours), min(theirs)
    print(f"paper-08 per 10-s run: this tree {t_ours * 1e3:.3f} ms, baseline {src} "
          f"{t_base * 1e3:.3f} ms (best of {rounds} interleaved medians of {runs}); "
          f"ratio baseline/this {t_base / t_ours:.2f}x; target <= 4 ms: "
          f"{'MET' if t_ours <= 4e-3 else 'NOT MET'}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30, help="timed compiled runs (≥ 20)")
    ap.add_argument("--baseline-src", default=None, metavar="DIR",
                    help="another flexarm source tree to time paper-08 against")
    args = ap.parse_args()
    runs = max(20, args.runs)
    if args.baseline_src:
        compare_with_baseline(args.baseline_src, runs)

    plant = plant_preset("paper", contact_ratio=0.8)
    settings = SimSettings(duration=10.0)
    pd = PDController(kp=200.0, kd=20.0, trajectory=PaperTrajectory())
    t_pd, r_pd = _time_case("PD on θm (engine only)", plant, pd, settings, runs)

    # the full paper loop: Blocks III → II → IV inside the kernel (scenario paper-08)
    scenario = load_scenario("paper-08")
    t_full, r_full = _time_case("paper-08: fictitious arm + impedance + APIDSMC + DO",
                                scenario.plant, scenario.controller, scenario.sim, runs)

    for label, ratio in (("PD", r_pd), ("paper-08", r_full)):
        ok_ratio = ratio >= TARGET_RATIO
        print(f"{label:9s} target ratio >= {TARGET_RATIO:g}x : "
              f"{'MET' if ok_ratio else 'NOT MET'} ({ratio:,.0f}x)")
    ok_time = t_pd <= TARGET_COMPILED_S
    print(f"PD        target compiled <= {TARGET_COMPILED_S * 1e3:g} ms : "
          f"{'MET' if ok_time else 'NOT MET'} ({t_pd * 1e3:.3f} ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
