"""Study benchmark: end-to-end ``flexarm mc`` against the batch kernel alone, in one run.

Scenario ``paper-08`` (APIDSMC + DO + fictitious arm, λ = 0.8, T = 1 ms, t_f = 10 s), the
tip mass drawn within ±10 % (``--dist 'plant.link.tip_mass=rel(10%)' --seed 1``):

* **kernel only**: the same variants prepared once (:func:`flexarm.sim.batch.prepare_batch`)
  and run by the lockstep kernel on all cores (:func:`flexarm.sim.batch.run_prepared`):
  runs per second of the compiled code, nothing else;
* **end to end**: ``flexarm mc paper-08 … -n N -o DIR -q`` in a subprocess for each N —
  the CLI's start, the plan, every chunk (perturbation, checks, kernel, verdicts, part
  files), the final table and summary — its wall time, runs per second and peak memory
  (the child's maximum resident set).

The kernel is measured before and after the subprocesses and the better of the two is the
reference (the machine is shared: CPU steal varies within minutes). Both rates are printed
with their ratio; the goals of the issue (≥ 85 % of the kernel at N = 100 000, ≥ 80 % at
20 000; peak memory at 100 000 at most 1.5× that at 10 000) are printed as met or not —
this is a script, never a test that fails on wall-clock time. The last line is one JSON
object: ``kernel_runs_per_s``, ``kernel_runs_per_cpu_s``, and per N ``runs_per_s``,
``fraction_of_kernel`` (wall), ``fraction_of_kernel_cpu`` (CPU time of all threads, the
steadier measure when other machines' load steals cycles), ``seconds``, ``cpu_seconds``,
``peak_mb``::

    python benchmarks/bench_study.py [--sizes 10000 20000 100000] [--kernel-runs 10000]

The kernel must be compiled first (a first ``flexarm mc`` compiles it; its compile time is
not what this benchmark measures).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DIST = "plant.link.tip_mass=rel(10%)"
SEED = 1
GOALS = {100_000: 0.85, 20_000: 0.80}
MEMORY_GOAL = 1.5


def _prepared(n: int):
    """The plan's first ``n`` variants as the kernel's arrays (as a chunk prepares them)."""
    from flexarm.io.perturber import Perturber
    from flexarm.io.scenario import load_scenario
    from flexarm.sim.batch import prepare_batch
    from flexarm.studies.montecarlo import mc_plan

    base = load_scenario("paper-08")
    plan = mc_plan(base, [DIST], samples=n, seed=SEED)
    perturb = Perturber(base)
    ss = [perturb(v.overrides) for v in plan.variants]
    return prepare_batch([s.plant for s in ss], [s.controller for s in ss], base.sim,
                         initials=[s.initial for s in ss], sensors=[s.sensors for s in ss],
                         metric_windows=(base.metrics.t_c, base.metrics.t_p))


def kernel_rate(n: int) -> tuple[float, float]:
    """Runs per second (wall, and per CPU-second of all threads) of the lockstep kernel
    alone on ``n`` prepared variants."""
    from flexarm.sim.batch import run_prepared

    run_prepared(_prepared(64), kernel="lockstep")  # loaded and warm
    prepared = _prepared(n)
    c0 = _cpu_self()
    t0 = time.perf_counter()
    run_prepared(prepared, kernel="lockstep")
    wall = time.perf_counter() - t0
    return n / wall, n / (_cpu_self() - c0)


def _cpu_self() -> float:
    import resource

    u = resource.getrusage(resource.RUSAGE_SELF)  # every thread of this process
    return u.ru_utime + u.ru_stime


def end_to_end(n: int) -> tuple[float, float, float]:
    """(wall seconds, peak resident MB, CPU seconds) of ``flexarm mc … -n n`` in a
    subprocess."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "flexarm", "mc", "paper-08", "--dist", DIST, "-n", str(n),
               "--seed", str(SEED), "-o", str(Path(tmp) / "mc"), "-q"]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        seconds = time.perf_counter() - t0
        out, err = proc.stdout.read().decode(), proc.stderr.read().decode()
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            raise SystemExit(f"flexarm mc -n {n} failed ({proc.returncode}): {err or out}")
        parts = len(list((Path(tmp) / "mc" / "parts").glob("*.parquet")))
    cpu = usage.ru_utime + usage.ru_stime
    print(f"  end to end N = {n:>7}: {seconds:7.2f} s, {n / seconds:7.0f} runs/s, "
          f"{n / cpu:7.0f} runs per CPU-s, peak {usage.ru_maxrss / 1024:6.0f} MB, "
          f"{parts} part files", flush=True)
    return seconds, usage.ru_maxrss / 1024, cpu  # ru_maxrss is in KiB on Linux


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 20_000, 100_000])
    ap.add_argument("--kernel-runs", type=int, default=10_000,
                    help="variants of the kernel-only measurement")
    args = ap.parse_args(argv)
    import numba

    print(f"paper-08, {DIST}, {numba.config.NUMBA_NUM_THREADS} threads", flush=True)
    k1, c1 = kernel_rate(args.kernel_runs)
    print(f"  kernel only (N = {args.kernel_runs}): {k1:7.0f} runs/s, {c1:7.0f} runs per CPU-s",
          flush=True)
    e2e = {n: end_to_end(n) for n in args.sizes}
    k2, c2 = kernel_rate(args.kernel_runs)
    print(f"  kernel only again:          {k2:7.0f} runs/s, {c2:7.0f} runs per CPU-s",
          flush=True)
    kernel, kernel_cpu = max(k1, k2), max(c1, c2)
    out = {"kernel_runs_per_s": round(kernel, 1),
           "kernel_runs_per_cpu_s": round(kernel_cpu, 1),
           "threads": numba.config.NUMBA_NUM_THREADS}
    print(f"reference: the better kernel rate, {kernel:.0f} runs/s ({kernel_cpu:.0f} per "
          "CPU-s); the CPU-time fraction is the steadier one on a shared machine")
    for n, (seconds, peak, cpu) in e2e.items():
        frac = n / seconds / kernel
        frac_cpu = n / cpu / kernel_cpu
        goal = GOALS.get(n)
        verdict = "" if goal is None else (f" (goal ≥ {goal:.0%}: "
                                           f"{'met' if frac >= goal else 'NOT met'})")
        print(f"  N = {n:>7}: {frac:6.1%} of the kernel's wall rate{verdict}, "
              f"{frac_cpu:6.1%} of its CPU rate")
        out[str(n)] = {"runs_per_s": round(n / seconds, 1), "fraction_of_kernel": round(frac, 3),
                       "fraction_of_kernel_cpu": round(frac_cpu, 3),
                       "seconds": round(seconds, 2), "cpu_seconds": round(cpu, 2),
                       "peak_mb": round(peak, 1)}
    if 10_000 in e2e and 100_000 in e2e:
        ratio = e2e[100_000][1] / e2e[10_000][1]
        print(f"  peak memory 100 000 / 10 000: {ratio:.2f}× (goal ≤ {MEMORY_GOAL}×: "
              f"{'met' if ratio <= MEMORY_GOAL else 'NOT met'})")
        out["memory_ratio"] = round(ratio, 2)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
