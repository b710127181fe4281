"""Environment steps per second: the single env, the vector env (N arms in one compiled
call) and a plain Python loop over N single envs, measured in the same run.

    python benchmarks/bench_env.py [--arms 64] [--steps 2000]

The arm is paper-08's at the 1-ms period, driven by 1 V. The script also runs on the
environments' older API (``FlexarmEnv(settings)``, before flexarm.envs took a scenario),
so that ``PYTHONPATH=<old tree>/src python benchmarks/bench_env.py`` times an older
commit beside this one. Prints, last, one JSON line. A plain script: it never fails a test
on wall-clock time.
"""

from __future__ import annotations

import argparse
import inspect
import json
import time

import numpy as np

from flexarm.envs.arm import FlexarmEnv, FlexarmVectorEnv
from flexarm.params import SimSettings

#: the environments take a scenario (else: the older API, SimSettings first)
SCENARIO_API = "scenario" in inspect.signature(FlexarmEnv).parameters


def make(duration: float, arms: int | None = None):
    """(env, action of 1 V) of the single env, or of the vector env with ``arms`` arms."""
    if SCENARIO_API:
        kw = {"episode_length": duration, "action": "voltage"}
        env = FlexarmEnv("paper-08", **kw) if arms is None else FlexarmVectorEnv(
            arms, "paper-08", **kw)
        return env, np.ones((1,) if arms is None else (arms, 1))
    settings = SimSettings(duration=duration)
    env = FlexarmEnv(settings) if arms is None else FlexarmVectorEnv(arms, settings)
    return env, np.ones(1 if arms is None else arms)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, default=64)
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    duration = args.steps * 1e-3 + 1.0
    env, act = make(duration)
    env.reset(seed=0)
    env.step(act)  # compile
    t0 = time.perf_counter()
    for _ in range(args.steps):
        env.step(act)
    single = args.steps / (time.perf_counter() - t0)
    venv, vact = make(duration, args.arms)
    venv.reset(seed=0)
    venv.step(vact)
    t0 = time.perf_counter()
    for _ in range(args.steps):
        venv.step(vact)
    vector = args.arms * args.steps / (time.perf_counter() - t0)
    envs = [make(duration)[0] for _ in range(args.arms)]
    for e in envs:
        e.reset(seed=0)
    n_loop = max(1, args.steps // 10)
    t0 = time.perf_counter()
    for _ in range(n_loop):
        for e in envs:
            e.step(act)
    loop = args.arms * n_loop / (time.perf_counter() - t0)
    print(f"single env: {single:,.0f} steps/s; vector env ({args.arms} arms): {vector:,.0f} "
          f"arm-steps/s; Python loop over {args.arms} envs: {loop:,.0f} arm-steps/s; "
          f"vector/loop {vector / loop:.1f}x")
    print(json.dumps({"single_steps_per_s": single, "vector_arm_steps_per_s": vector,
                      "loop_arm_steps_per_s": loop, "arms": args.arms}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
