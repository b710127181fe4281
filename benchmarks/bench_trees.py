"""Speed of two (or more) source trees in one run: the paper-08 single run and its lockstep
batch, old against new, on a shared machine.

One persistent worker process per tree (its ``src`` first on the path; ``-`` is the
installed tree), each compiling (or loading) its kernels before timing starts; then rounds
in which every worker times once in turn, so that a slow spell of the machine falls on
every tree alike. Reported per tree, best over the rounds:

* ``single``: the minimum CPU time of one paper-08 run of 10 s (``simulate``, full traces);
* ``lockstep``: N paper-08 variants (tip mass within ±5 %) through the lockstep kernel,
  the preparation (``prepare_batch``) and the kernel (``run_prepared``) timed apart,
  the kernel as runs per second of wall time and of CPU time (summed over the threads).

The speeds relative to the first tree (×, above 1: faster) are the result: the same
pair measured twice in opposite orders differs by a few per cent here, so read a
difference below that as none::

    python benchmarks/bench_trees.py OLD/src - [--rounds 10] [--n 2000] [--only single]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

WORKER = r'''
import sys, time
import numpy as np
from flexarm.io.scenario import load_scenario
from flexarm.sim.batch import prepare_batch, run_prepared
from flexarm.sim.engine import simulate
s = load_scenario("paper-08")
N = int(sys.argv[1])
rng = np.random.default_rng(0)
link = s.plant.link
plants = [s.plant.model_copy(update={"link": link.model_copy(update={
    "tip_mass": link.tip_mass * (1 + 0.05 * rng.uniform(-1, 1))})}) for _ in range(N)]
simulate(s.plant, s.controller, s.sim)
if N:
    run_prepared(prepare_batch(plants[:8], s.controller, s.sim), kernel="lockstep")
print("ready", flush=True)
for line in sys.stdin:
    if line.strip() == "single":
        best = 1e9
        for _ in range(5):
            c = time.process_time()
            simulate(s.plant, s.controller, s.sim)
            best = min(best, time.process_time() - c)
        print(best, flush=True)
    else:
        t0 = time.perf_counter()
        prep = prepare_batch(plants, s.controller, s.sim)
        t1 = time.perf_counter()
        c1 = time.process_time()
        run_prepared(prep, kernel="lockstep")
        print(t1 - t0, time.perf_counter() - t1, time.process_time() - c1, flush=True)
'''


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", help="src directories; '-' for the installed tree")
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--n", type=int, default=2000, help="variants of the lockstep batch")
    ap.add_argument("--only", choices=("single", "lockstep"))
    args = ap.parse_args()
    n = 0 if args.only == "single" else args.n
    workers = []
    for tree in args.trees:
        env = dict(os.environ)
        if tree != "-":
            env["PYTHONPATH"] = tree
        p = subprocess.Popen([sys.executable, "-c", WORKER, str(n)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, env=env)
        if p.stdout.readline().strip() != "ready":
            raise SystemExit(f"{tree}: the worker did not start")
        workers.append(p)
    single = [float("inf")] * len(workers)
    lock = [[float("inf")] * 3 for _ in workers]
    for _ in range(args.rounds):
        for i, p in enumerate(workers):
            if args.only != "lockstep":
                p.stdin.write("single\n")
                p.stdin.flush()
                single[i] = min(single[i], float(p.stdout.readline()))
            if n:
                p.stdin.write("lockstep\n")
                p.stdin.flush()
                got = [float(v) for v in p.stdout.readline().split()]
                lock[i] = [min(a, b) for a, b in zip(lock[i], got, strict=True)]
    for p in workers:
        p.stdin.close()
        p.wait()
    for i, tree in enumerate(args.trees):
        parts = [f"{tree:24s}"]
        if args.only != "lockstep":
            parts.append(f"single {single[i] * 1e3:7.2f} ms CPU "
                         f"(speed ×{single[0] / single[i]:.3f})")
        if n:
            prep, wall, cpu = lock[i]
            parts.append(f"lockstep N={n}: prepare {prep * 1e3:6.1f} ms, kernel "
                         f"{n / wall:6.1f} runs/s wall (speed ×{lock[0][1] / wall:.3f}), "
                         f"{n / cpu:6.1f} runs/s CPU (×{lock[0][2] / cpu:.3f})")
        print("  ".join(parts))


if __name__ == "__main__":
    main()
