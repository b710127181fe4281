"""Environment steps per second: the single env, the vector env (N arms in one compiled
call) and a plain Python loop over N single envs, measured in the same run.

    python benchmarks/bench_env.py [--arms 64] [--steps 2000]

Prints, last, one JSON line. A plain script: it never fails a test on wall-clock time.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from flexarm.envs.arm import FlexarmEnv, FlexarmVectorEnv
from flexarm.params import SimSettings


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, default=64)
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    settings = SimSettings(duration=args.steps * 1e-3 + 1.0)
    env = FlexarmEnv(settings)
    env.reset(seed=0)
    env.step(np.array([1.0]))  # compile
    t0 = time.perf_counter()
    for _ in range(args.steps):
        env.step(np.array([1.0]))
    single = args.steps / (time.perf_counter() - t0)
    venv = FlexarmVectorEnv(args.arms, settings)
    venv.reset(seed=0)
    act = np.ones(args.arms)
    venv.step(act)
    t0 = time.perf_counter()
    for _ in range(args.steps):
        venv.step(act)
    vector = args.arms * args.steps / (time.perf_counter() - t0)
    envs = [FlexarmEnv(settings) for _ in range(args.arms)]
    for e in envs:
        e.reset(seed=0)
    n_loop = max(1, args.steps // 10)
    t0 = time.perf_counter()
    for _ in range(n_loop):
        for e in envs:
            e.step(np.array([1.0]))
    loop = args.arms * n_loop / (time.perf_counter() - t0)
    print(f"single env: {single:,.0f} steps/s; vector env ({args.arms} arms): {vector:,.0f} "
          f"arm-steps/s; Python loop over {args.arms} envs: {loop:,.0f} arm-steps/s; "
          f"vector/loop {vector / loop:.1f}x")
    print(json.dumps({"single_steps_per_s": single, "vector_arm_steps_per_s": vector,
                      "loop_arm_steps_per_s": loop, "arms": args.arms}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
