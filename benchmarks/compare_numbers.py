"""Bit-for-bit comparison of this source tree's numbers with another's (e.g. an older commit).

Runs, in each tree (a subprocess with that tree's ``src`` first on the path and a cache of
its own): the four paper runs (λ = 0.7, 0.8, with and without the disturbance observer),
every logged signal and the final state; a batch of 40 perturbed paper-08 variants through
``simulate_batch`` (the per-variant kernel and the lockstep kernel, forced each way) and a
20-sample Monte Carlo table; a PD controller on the lumped and the beam plants, with
ideal and with noisy, quantised, delayed sensors, one run each and a batch of 5 through
both kernels. Then compares every array exactly (``np.array_equal``, NaN
equal to NaN) and prints one line per item and a verdict::

    python benchmarks/compare_numbers.py --source OLD/src

Exit status 0 when everything is equal bit for bit, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

JOB = r'''
import sys, numpy as np
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario
out = {}
for lam in (0.7, 0.8):
    for do in (True, False):
        s = apply_overrides(load_scenario("paper-08"),
                            [f"plant.environment.contact_ratio={lam}",
                             f"controller.observer={'true' if do else 'false'}"])
        r = run_scenario(s)
        for name, v in [*r.signals.items(), *r.internals.items()]:
            out[f"run lam={lam} do={do} {name}"] = np.asarray(v, dtype=float)
        rows = [[e.time, *np.asarray([] if e.state is None else e.state, dtype=float)]
                for e in r.events]
        out[f"run lam={lam} do={do} events"] = np.array(rows) if rows else np.zeros((0, 2))
        out[f"run lam={lam} do={do} final_state"] = np.asarray(r.final_state, dtype=float)
from flexarm.sim.batch import simulate_batch
from flexarm.params import SimSettings
base = load_scenario("paper-08")
rng = np.random.default_rng(3)
m0 = base.plant.link.tip_mass
plants = [base.plant.replace(link=dict(base.plant.link.model_dump(),
                                       tip_mass=m0 * (1 + 0.1 * rng.uniform(-1, 1))))
          for _ in range(40)]
settings = base.sim.model_copy(update={"duration": 3.0})
for kernel in KERNELS:
    b = simulate_batch(plants, base.controller, settings, **kernel[1])
    for k, v in b.metrics.items():
        out[f"batch {kernel[0]} {k}"] = np.asarray(v, dtype=float)
    out[f"batch {kernel[0]} final_state"] = np.asarray(b.final_state, dtype=float)
import math
from flexarm.control.pd import PDController
from flexarm.control.trajectory import RampTrajectory
from flexarm.params import SensorParams, plant_preset
from flexarm.sim.engine import simulate
pd = PDController(kp=200.0, kd=20.0, trajectory=RampTrajectory(end=math.radians(30.0), t_end=0.6))
noisy = SensorParams(encoder_resolution=1e-4, velocity="difference", torque_noise_std=0.01,
                     seed=5, computation_delay=True)
for link in ("lumped", "beam"):
    pl = plant_preset("paper", contact_ratio=0.8, link_model=link)
    pd_settings = SimSettings(duration=2.0)
    for sname, sens in (("ideal", None), ("noisy", noisy)):
        r = simulate(pl, pd, pd_settings, sensors=sens)
        for name, v in r.signals.items():
            out[f"pd {link} {sname} {name}"] = np.asarray(v, dtype=float)
        out[f"pd {link} {sname} final_state"] = np.asarray(r.final_state, dtype=float)
    pls = [pl.replace(link=dict(pl.link.model_dump(), tip_mass=pl.link.tip_mass * (1 + 0.2 * j)))
           for j in range(5)]
    for kernel in KERNELS[:2]:
        b = simulate_batch(pls, pd, pd_settings, sensors=[noisy] * 5, **kernel[1])
        for k, v in b.metrics.items():
            out[f"pd batch {link} {kernel[0]} {k}"] = np.asarray(v, dtype=float)
        out[f"pd batch {link} {kernel[0]} final_state"] = np.asarray(b.final_state, dtype=float)
from flexarm.studies.montecarlo import mc_plan
from flexarm.studies.runner import run_plan
short = apply_overrides(base, ["sim.duration=5"])
t = run_plan(mc_plan(short, ["plant.link.tip_mass=rel(30%)"], samples=20, seed=4,
                     chunk_size=8)).table
for c in t.columns:
    if t[c].dtype.kind in "fiub":
        out[f"mc {c}"] = t[c].to_numpy(dtype=float)
np.savez(sys.argv[1], **out)
'''


def _kernels(source: str | None) -> str:
    """The batch kernels to force, by the keyword each tree's simulate_batch takes."""
    return repr([("lockstep", {"kernel": "lockstep"}), ("reference", {"kernel": "reference"}),
                 ("reference-serial", {"kernel": "reference", "parallel": False})])


def run(source: str | None, path: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",)}
    with tempfile.TemporaryDirectory(prefix="flexarm-cmp-cache-") as cache:
        env["FLEXARM_CACHE_DIR"] = os.environ.get("FLEXARM_CACHE_DIR", cache) if not source \
            else cache
        if source:
            env["PYTHONPATH"] = source
        code = JOB.replace("KERNELS", _kernels(source))
        subprocess.run([sys.executable, "-c", code, str(path)], check=True, env=env)
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", required=True, help="the other tree's src directory")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        mine = run(None, Path(tmp) / "this.npz")
        other = run(args.source, Path(tmp) / "other.npz")
    bad = 0
    for k in sorted(set(mine) | set(other)):
        if k not in mine or k not in other:
            print(f"only in {'this' if k in mine else 'other'}: {k}")
            bad += 1
            continue
        a, b = mine[k], other[k]
        same = a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
        if not same:
            bad += 1
            d = np.nanmax(np.abs(a - b)) if a.shape == b.shape else "shape"
            print(f"DIFFERS {k}: max |Δ| = {d}")
    print(f"{len(mine)} arrays compared, {bad} differ: "
          f"{'bit for bit equal' if bad == 0 else 'NOT equal'}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
