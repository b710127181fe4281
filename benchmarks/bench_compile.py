"""Compile-time benchmark: what a cold cache costs, kernel by kernel and as a newcomer sees it.

Each measurement runs in a fresh process with a fresh, empty ``FLEXARM_CACHE_DIR``:

* ``kernels``: every kernel the suite and the README's commands use, compiled alone
  (:func:`flexarm.sim.compile_cache.compile_kernel`), with numba's compile events recorded
  (``numba.core.event``): the kernel's wall time and the functions that took longest to
  compile (exclusive of the callees they compiled);
* ``newcomer``: the README's commands in order on one fresh cache — ``flexarm run paper-08
  -o out``, then the study/sweep/mc/plot examples — as wall time of each command;
* ``--source DIR`` times the same in another source tree (an older commit's ``src``) in the
  same run, for a before/after table on one machine under one load.

A plain script: it prints a table and one JSON line, it never fails on time::

    python benchmarks/bench_compile.py [--only kernels|newcomer] [--source OLD/src] [--top 8]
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

#: name -> Python that compiles one kernel (run in a fresh process)
KERNELS = {
    "paper-08 single run": "_paper08(batch=False)",
    "paper-08 lockstep batch": "_paper08(batch=True)",
    "paper-08 few-variant batch": "_paper08_few()",
    "pd lumped": "_pd(None)",
    "pd beam": "_pd('beam')",
    "pd beam lockstep batch": "_pd('beam', batch=True)",
    "user controller (tests/extension)": "_user()",
}

#: name -> (warm-up run first in a process of its own on the same cache, timed job): a
#: user's first controller after flexarm's own kernels were cached, and after an edit of
#: its step (the warm-up runs the step before the edit)
WARM = {
    "user controller, flexarm cached": ("_paper08(batch=False)", "_user()"),
    "user controller, after an edit of its step": ("_paper08(batch=False); _user()",
                                                   "_edit_user(); _user()"),
}

_PRELUDE = r'''
import math, sys, time, json
from numba.core import event as ev
rec = ev.RecordingListener()
ev.register("numba:compile", rec)
def _paper08(batch):
    from flexarm.io.scenario import load_scenario
    from flexarm.sim.compile_cache import compile_kernel
    s = load_scenario("paper-08")
    compile_kernel(s.plant, s.controller, s.sim, batch=batch)
def _paper08_few():
    from flexarm.io.scenario import load_scenario
    from flexarm.sim.batch import simulate_batch
    s = load_scenario("paper-08")
    one = s.sim.model_copy(update={"duration": s.sim.sample_time, "log_every": 1})
    simulate_batch([s.plant] * 4, s.controller, one)
def _pd(link_model, batch=False):
    from flexarm.control.pd import PDController
    from flexarm.control.trajectory import RampTrajectory
    from flexarm.params import SimSettings, plant_preset
    from flexarm.sim.compile_cache import compile_kernel
    pd = PDController(kp=200.0, kd=20.0,
                      trajectory=RampTrajectory(end=math.radians(30.0), t_end=0.6))
    kw = {} if link_model is None else {"link_model": link_model}
    compile_kernel(plant_preset("paper", contact_ratio=0.8, **kw), pd, SimSettings(),
                   batch=batch)
def _user_dir():
    import os, shutil
    d = os.path.join(os.environ["FLEXARM_CACHE_DIR"], "user")
    if not os.path.isdir(d):
        os.makedirs(d)
        shutil.copy("tests/extension/my_controller.py", d)
    return d
def _edit_user():
    import os
    p = os.path.join(_user_dir(), "my_controller.py")
    text = open(p).read()
    open(p, "w").write(text.replace("cs[0] += e", "cs[0] += 1.0 * e"))
def _user():
    sys.path.insert(0, _user_dir())
    from my_controller import SetpointPD
    from flexarm import SimSettings, plant_preset, simulate
    simulate(plant_preset("paper", contact_ratio=0.8), SetpointPD(0.3, 50.0, 5.0),
             SimSettings(duration=0.01))
t0 = time.perf_counter()
import flexarm  # noqa
t_import = time.perf_counter() - t0
t0 = time.perf_counter()
JOB
wall = time.perf_counter() - t0
stack, excl, count = [], {}, {}
for ts, e in rec.buffer:
    f = e.data["dispatcher"].py_func if "dispatcher" in e.data else None
    name = getattr(f, "__qualname__", "?")
    mod = getattr(f, "__module__", None) or "?"
    key = f"{mod.rsplit('.', 1)[-1][:28]}.{name}"
    if e.is_start:
        stack.append([key, ts, 0.0])
        count[key] = count.get(key, 0) + 1
    else:
        k, t1, child = stack.pop()
        dt = ts - t1
        excl[k] = excl.get(k, 0.0) + dt - child
        if stack:
            stack[-1][2] += dt
n = sum(1 for _, e in rec.buffer if e.is_start)
print("RESULT " + json.dumps({"wall": wall, "import": t_import, "compiles": n,
                              "top": sorted(excl.items(), key=lambda kv: -kv[1]),
                              "repeated": {k: c for k, c in count.items() if c > 1}}))
'''


def _env(source: str | None, cache: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["FLEXARM_CACHE_DIR"] = cache
    if source:
        env["PYTHONPATH"] = source
    return env


def kernel(job: str, source: str | None, warm: str | None = None) -> dict:
    with tempfile.TemporaryDirectory(prefix="flexarm-bench-cache-") as cache:
        if warm:
            subprocess.run([sys.executable, "-c", _PRELUDE.replace("JOB", warm)], check=True,
                           capture_output=True, env=_env(source, cache),
                           cwd=Path(__file__).resolve().parents[1])
        code = _PRELUDE.replace("JOB", job)
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=_env(source, cache), cwd=Path(__file__).resolve().parents[1])
        for line in r.stdout.splitlines():
            if line.startswith("RESULT "):
                return json.loads(line[7:])
        raise RuntimeError(f"{job}: {r.stderr[-2000:]}")


NEWCOMER = [
    ["run", "paper-08", "-o", "{out}/out"],
    ["study", "payload", "--duration", "5", "-o", "{out}/payload"],
    ["sweep", "paper-08", "--grid", "plant.environment.contact_ratio=0.6,0.8", "--grid",
     "controller.desired_force=15,20", "--set", "sim.duration=5", "-o", "{out}/sweep"],
    ["mc", "paper-08", "--dist", "plant.link.tip_mass=rel(30%)", "-n", "20", "--seed", "1",
     "--set", "sim.duration=5", "-o", "{out}/mc"],
    ["plot", "{out}/sweep", "-o", "{out}/sweep/figures", "--metric", "e_f_N"],
    ["plot", "{out}/mc", "-o", "{out}/mc/figures"],
]


def newcomer(source: str | None) -> list[tuple[str, float]]:
    times = []
    with tempfile.TemporaryDirectory(prefix="flexarm-bench-cache-") as cache, \
            tempfile.TemporaryDirectory(prefix="flexarm-bench-out-") as out:
        for args in NEWCOMER:
            argv = [a.format(out=out) for a in args]
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "flexarm", *argv, "-q"]
                               if argv[0] != "plot" else [sys.executable, "-m", "flexarm", *argv],
                               capture_output=True, text=True, env=_env(source, cache))
            dt = time.perf_counter() - t0
            if r.returncode not in (0, 1):
                raise RuntimeError(f"flexarm {' '.join(argv)}: {r.stderr[-2000:]}")
            times.append((" ".join(args[:2]), dt))
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("kernels", "newcomer"))
    ap.add_argument("--source", help="another source tree (its src/) timed in the same run")
    ap.add_argument("--top", type=int, default=6)
    ap.add_argument("--kernel", action="append", help="only these kernels (names as listed)")
    args = ap.parse_args()
    trees = [("this", None)] + ([("other", args.source)] if args.source else [])
    out: dict = {}
    if args.only in (None, "kernels"):
        names = args.kernel or [*KERNELS, *WARM]
        for name in names:
            for label, src in trees:
                r = (kernel(KERNELS[name], src) if name in KERNELS
                     else kernel(WARM[name][1], src, warm=WARM[name][0]))
                out.setdefault("kernels", {}).setdefault(name, {})[label] = r["wall"]
                print(f"{name:36s} {label:6s} {r['wall']:7.1f} s  ({r['compiles']} compiles; "
                      f"import {r['import']:.1f} s)", flush=True)
                for k, dt in r["top"][: args.top]:
                    print(f"    {dt:6.2f} s  {k}")
                if r.get("repeated"):  # compiled for several signatures (literals, types)
                    print("    compiled more than once: " + ", ".join(
                        f"{k} ×{c}" for k, c in sorted(r["repeated"].items())))
    if args.only in (None, "newcomer"):
        for label, src in trees:
            times = newcomer(src)
            total = sum(t for _, t in times)
            out.setdefault("newcomer", {})[label] = dict(times, total=total)
            for cmd, t in times:
                print(f"flexarm {cmd:24s} {label:6s} {t:7.1f} s", flush=True)
            print(f"newcomer total {label}: {total:.1f} s (first run {times[0][1]:.1f} s, "
                  f"the rest {total - times[0][1]:.1f} s)", flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
