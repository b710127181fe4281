"""Roll out the PD baseline and a random policy in the Gymnasium environment.

    python scripts/env_rollout.py [--episodes 3] [--duration 5] [--period 0.01]

Prints each episode's return, contact time, final force and ending (needs ``flexarm[rl]``).
"""

from __future__ import annotations

import argparse

import numpy as np

from flexarm.envs import OBS_NAMES, FlexarmEnv

I_THM, I_DTHM, I_THD, I_FE = (OBS_NAMES.index(n) for n in
                              ("motor_angle", "motor_rate", "theta_d", "contact_force"))


def pd_policy(obs):
    """A PD on the motor angle towards θd (normalised action: ±1 is ±u_sat = ±10 V)."""
    u = 200.0 * (obs[I_THD] - obs[I_THM]) - 20.0 * obs[I_DTHM]
    return np.clip([u / 10.0], -1.0, 1.0).astype(np.float32)


def rollout(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        total += r
        if term or trunc:
            return total, info, obs[I_FE]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--period", type=float, default=0.01)
    args = ap.parse_args()
    env = FlexarmEnv("paper-08", episode_length=args.duration, control_period=args.period,
                     randomize={"contact_ratio": (0.6, 0.9), "surface_angle_deg": (22.0, 28.0)})
    rng = np.random.default_rng(0)
    policies = {"pd": pd_policy,
                "random": lambda obs: rng.uniform(-1.0, 1.0, size=1).astype(np.float32)}
    for name, policy in policies.items():
        for ep in range(args.episodes):
            ret, info, fe = rollout(env, policy, ep)
            tc = info["episode_metrics"]["t_contact_s"]
            print(f"{name:6s} episode {ep}: return {ret:10.4f}, contact at "
                  f"{'never' if tc != tc else f'{tc:.3f} s'}, final F_e {fe:7.2f} N, "
                  f"ended: {', '.join(info['termination'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
