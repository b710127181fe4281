"""Shared by the example scripts: argument parsing and running the shipped paper scenarios."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def parse(description: str, outputs: tuple[str, ...]) -> argparse.Namespace:
    """PNG path argument(s) and --duration (default: env FLEXARM_EXAMPLE_DURATION, else 10 s)."""
    parser = argparse.ArgumentParser(description=description)
    for i, name in enumerate(outputs):
        parser.add_argument(name, type=Path, nargs=None if i == 0 else "?",
                            help=f"where to save the PNG ({name})")
    default = float(os.environ.get("FLEXARM_EXAMPLE_DURATION", "10.0"))
    parser.add_argument("--duration", type=float, default=default,
                        help="simulated time t_f [s] (the paper: 10 s)")
    return parser.parse_args()


def run(name: str, duration: float):
    """Load a shipped scenario, shorten it to ``duration`` if asked, and simulate it."""
    from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario

    s = load_scenario(name)
    if duration != s.sim.duration:
        sets = [f"sim.duration={duration!r}"]
        if s.metrics.t_p >= duration:  # keep the eq. (54) windows inside the shorter run
            sets += [f"metrics.t_c={duration / 3!r}", f"metrics.t_p={duration / 2!r}"]
        s = apply_overrides(s, sets)
    return run_scenario(s, raise_on_failure=True)


def save(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    print(f"saved {path}")
