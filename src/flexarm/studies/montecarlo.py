"""Monte Carlo over parameter distributions, every sample seeded on its own.

A distribution is a key path (as ``flexarm run --set``) and one of::

    uniform(a, b)      a ≤ x < b
    normal(mean, std)  Gaussian
    rel(p%)            uniform within ±p % of the base scenario's value
    relnormal(p%)      Gaussian around the base value with std p % of it

Seeding: the study's ``seed`` is the entropy of a :class:`numpy.random.SeedSequence`;
sample k draws from ``default_rng(SeedSequence(seed, spawn_key=(k,)))`` — exactly the
k-th child of ``SeedSequence(seed).spawn(...)`` — its distributions in the order given.
Sample k therefore depends on (seed, k) only: the table records both, and
:func:`replay_sample` runs any sample alone and gets the same numbers. A sample whose
drawn value is out of a parameter's range (a negative mass from a wide normal) is a
row with status ``"invalid"``, not an error of the study.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import ParameterError
from .plan import LazyVariants
from .runner import StudyPlan, Variant, run_chunk
from ..io.scenario import format_value
from .sweep import base_value

__all__ = [
    "Distribution",
    "mc_plan",
    "parse_distribution",
    "replay_sample",
    "sample_rng",
    "sample_variant",
]

Kind = Literal["uniform", "normal", "rel", "relnormal"]
_CALL = re.compile(r"^\s*(uniform|normal|rel|relnormal)\s*\((.*)\)\s*$")
MAX_SAMPLES = 10_000_000


@dataclass(frozen=True)
class Distribution:
    """A parameter distribution; ``a``, ``b`` are (low, high), (mean, std) or (p %, 0)."""

    key: str
    kind: Kind
    a: float
    b: float = 0.0

    def draw(self, rng: np.random.Generator, base: float) -> float:
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "normal":
            return float(rng.normal(self.a, self.b))
        if self.kind == "rel":
            return float(base * (1.0 + rng.uniform(-self.a, self.a) / 100.0))
        return float(base * (1.0 + rng.normal(0.0, self.a) / 100.0))

    def describe(self) -> str:
        if self.kind in ("rel", "relnormal"):
            return f"{self.key}={self.kind}({self.a:g}%)"
        return f"{self.key}={self.kind}({self.a!r}, {self.b!r})"


def parse_distribution(text: str) -> Distribution:
    """``key=uniform(a,b)`` / ``normal(m,s)`` / ``rel(p%)`` / ``relnormal(p%)``."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    where = f"--dist {text!r}"
    m = _CALL.match(raw) if sep else None
    if not key or m is None:
        raise ParameterError(f"{where}: expected key.path=uniform(a,b), normal(mean,std), "
                             "rel(p%) or relnormal(p%)")
    kind, args = m.group(1), [x.strip() for x in m.group(2).split(",") if x.strip()]
    try:
        if kind in ("rel", "relnormal"):
            if len(args) != 1:
                raise ValueError
            p = float(args[0].rstrip("%"))
            if not (np.isfinite(p) and p >= 0):
                raise ParameterError(f"{where}: p = {p!r}; valid range 0 ≤ p (percent)")
            return Distribution(key, kind, p)
        if len(args) != 2:
            raise ValueError
        a, b = float(args[0]), float(args[1])
    except ValueError:
        raise ParameterError(f"{where}: {kind}(…) takes "
                             f"{'one percentage' if kind.startswith('rel') else 'two numbers'}"
                             f", got {m.group(2)!r}") from None
    if not (np.isfinite(a) and np.isfinite(b)):
        raise ParameterError(f"{where}: the arguments must be finite numbers")
    if kind == "uniform" and not a < b:
        raise ParameterError(f"{where}: uniform(a, b) needs a < b, got a = {a!r}, b = {b!r}")
    if kind == "normal" and not b >= 0:
        raise ParameterError(f"{where}: normal(mean, std) needs std ≥ 0, got std = {b!r}")
    return Distribution(key, kind, a, b)


def sample_rng(seed: int, k: int) -> np.random.Generator:
    """The generator of sample k: ``default_rng(SeedSequence(seed, spawn_key=(k,)))``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,)))


def sample_variant(base, dists: list[Distribution], seed: int, k: int,
                   bases: dict | None = None) -> Variant:
    """Sample k of a Monte Carlo study as a :class:`~flexarm.studies.runner.Variant`."""
    rng = sample_rng(seed, k)
    if bases is None:
        bases = {d.key: base_value(base, d.key) for d in dists}
    params = {d.key: d.draw(rng, bases[d.key]) for d in dists}
    overrides = tuple(f"{key}={format_value(v)}" for key, v in params.items())
    return Variant(overrides=overrides, params=params, seed=seed, sample=k, label=f"sample {k}")


@dataclass(frozen=True)
class _Sampler:
    """``sampler(k)``: sample k of a Monte Carlo study (:func:`sample_variant`)."""

    base: object
    dists: tuple
    seed: int
    bases: dict

    def __call__(self, k: int) -> Variant:
        return sample_variant(self.base, list(self.dists), self.seed, k, self.bases)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed = {seed!r}: valid range seed ≥ 0 (an integer)")
    return int(seed)


def mc_plan(base, dists: list[Distribution] | list[str], *, samples: int, seed: int = 0,
            name: str | None = None, chunk_size: int | None = None,
            traces: bool = False) -> StudyPlan:
    """A :class:`~flexarm.studies.runner.StudyPlan` of ``samples`` Monte Carlo samples."""
    dists = [d if isinstance(d, Distribution) else parse_distribution(d) for d in dists]
    if not dists:
        raise ParameterError("mc: no distributions (give at least one --dist key=…)")
    keys = [d.key for d in dists]
    if len(set(keys)) != len(keys):
        raise ParameterError(f"mc: a key is given twice: {keys}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) \
            or not 1 <= samples <= MAX_SAMPLES:
        raise ParameterError(f"samples = {samples!r}: valid range 1 ≤ samples ≤ {MAX_SAMPLES}")
    seed = _check_seed(seed)
    bases = {d.key: base_value(base, d.key) for d in dists}
    for key, b in bases.items():
        if isinstance(b, bool) or not isinstance(b, (int, float)):
            raise ParameterError(f"--dist {key}: the base value {b!r} is not a number")
    from ..io.perturber import perturb

    perturb(base, [f"{k}={format_value(float(b))}" for k, b in bases.items()])
    config = {"distributions": [d.describe() for d in dists], "samples": int(samples),
              "seed": seed}
    # sample k from (seed, k) when its chunk runs: a plan of 10⁷ samples holds none of them
    exact = json.dumps([[d.key, d.kind, d.a, d.b] for d in dists] + [seed, int(samples)])
    variants = LazyVariants(int(samples), _Sampler(base, tuple(dists), seed, bases),
                            fingerprint=f"mc {exact}")
    return StudyPlan(kind="mc", name=name or f"{base.name}-mc", base=base, variants=variants,
                     config=config, chunk_size=chunk_size, traces=traces)


def replay_sample(base, dists: list[Distribution] | list[str], seed: int, k: int,
                  samples: int | None = None) -> dict:
    """Run Monte Carlo sample k alone (from its seed); returns its table row as a dict.
    With ``samples`` (the study's size), k must be one of its samples, 0 ≤ k < samples."""
    if samples is not None and not 0 <= int(k) < int(samples):
        raise ParameterError(f"replay = {k!r}: not a sample of this Monte Carlo of {samples} "
                             f"samples; valid range 0 ≤ replay ≤ {int(samples) - 1}")
    dists = [d if isinstance(d, Distribution) else parse_distribution(d) for d in dists]
    v = sample_variant(base, dists, _check_seed(seed), int(k))
    df, _ = run_chunk(base, [v], k)
    return df.iloc[0].to_dict()
