"""Roll out the PD baseline and a random policy in the Gymnasium environment.

    python scripts/env_rollout.py [--episodes 3] [--duration 5]

Prints each episode's return, contact time and final force (needs ``flexarm[rl]``).
"""

from __future__ import annotations

import argparse

import numpy as np

from flexarm.envs.arm import OBS_NAMES, FlexarmEnv
from flexarm.params import SimSettings


def pd_policy(obs):
    i, j = OBS_NAMES.index("motor_angle"), OBS_NAMES.index("theta_d")
    return np.clip([200.0 * (obs[j] - obs[i]) - 20.0 * obs[1]], -10.0, 10.0)


def rollout(env, policy, seed, options):
    obs, _ = env.reset(seed=seed, options=options)
    total, info = 0.0, {}
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        total += r
        if term or trunc:
            return total, info.get("contact_time"), obs[OBS_NAMES.index("contact_force")]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    args = ap.parse_args()
    env = FlexarmEnv(SimSettings(duration=args.duration))
    options = {"contact_ratio": (0.6, 0.9), "surface_angle_deg": (22.0, 28.0)}
    rng = np.random.default_rng(0)
    policies = {"pd": pd_policy,
                "random": lambda obs: rng.uniform(-10.0, 10.0, size=1)}
    for name, policy in policies.items():
        for ep in range(args.episodes):
            ret, tc, fe = rollout(env, policy, ep, options)
            print(f"{name:6s} episode {ep}: return {ret:10.4f}, contact at "
                  f"{'never' if tc is None else f'{tc:.3f} s'}, final F_e {fe:7.2f} N")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
