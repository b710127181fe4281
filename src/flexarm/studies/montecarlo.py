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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import ParameterError
from ..io.perturber import perturb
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
    """``sampler(k)``: sample k of a Monte Carlo study (:func:`sample_variant`);
    ``sampler.block(start, stop)``: samples start … stop − 1 together (:class:`SampleBlock`)."""

    base: object
    dists: tuple
    seed: int
    bases: dict

    def __call__(self, k: int) -> Variant:
        return sample_variant(self.base, list(self.dists), self.seed, k, self.bases)

    def block(self, start: int, stop: int) -> SampleBlock:
        keys = tuple(d.key for d in self.dists)
        return SampleBlock(keys, _draws(self.dists, self.bases, self.seed, start, stop),
                           self.seed, start)


class SampleBlock(Sequence):
    """Samples ``start`` … ``start + len − 1`` of a Monte Carlo study made together: their
    draws as one array (row j: sample start + j, a column per distribution, the numbers
    of :func:`sample_variant`), each :class:`~flexarm.studies.plan.Variant` made when
    asked for. A chunk reads the draws as columns (:meth:`plant_numbers`,
    :meth:`head_columns`); it holds numbers only, so a Dask task ships it cheaply."""

    def __init__(self, keys: tuple[str, ...], values: np.ndarray, seed: int, start: int):
        self.keys, self.values, self.seed, self.start = keys, values, int(seed), int(start)

    def __len__(self) -> int:
        return self.values.shape[0]

    def __getitem__(self, j):
        if isinstance(j, slice):
            return tuple(self[i] for i in range(*j.indices(len(self))))
        j = int(j) + len(self) if int(j) < 0 else int(j)
        if not 0 <= j < len(self):
            raise IndexError(f"sample {j} of a block of {len(self)}")
        params = dict(zip(self.keys, self.values[j].tolist(), strict=True))
        k = self.start + j
        return Variant(overrides=tuple(f"{key}={format_value(v)}" for key, v in params.items()),
                       params=params, seed=self.seed, sample=k, label=f"sample {k}")

    def labels(self) -> list[str]:
        """The samples' labels (``sample k``), as their variants' (without making them)."""
        return [f"sample {k}" for k in range(self.start, self.start + len(self))]

    def plant_numbers(self) -> tuple[tuple[str, ...], np.ndarray]:
        """(keys, draws): what the samples set, as :meth:`Perturber.plant_rows
        <flexarm.io.perturber.Perturber.plant_rows>` takes it."""
        return self.keys, self.values

    def head_columns(self, start: int) -> dict | None:
        """The samples' own columns of the study table
        (:func:`flexarm.studies.chunk.head_columns`; None: a seed past int64, typed as
        the rows' frame types it)."""
        import pandas as pd

        if start != self.start:
            raise ValueError(f"a block of samples from {self.start}, not {start}")
        if not -2**63 <= self.seed < 2**63:
            return None
        n = len(self)
        runs = np.arange(start, start + n, dtype=np.int64)
        return {"run": runs,
                "label": pd.Series(self.labels()).array,
                **{key: self.values[:, j].copy() for j, key in enumerate(self.keys)},
                "seed": np.full(n, self.seed, dtype=np.int64), "sample": runs.copy()}


# ---- the generators of many samples at once: SeedSequence(seed, spawn_key=(k,)) hashed
# for every k together (numpy's algorithm, uint32 arithmetic), PCG64's seeding of each
# (its 128-bit LCG), then one Generator set to each sample's state in turn draws exactly
# what default_rng(SeedSequence(seed, spawn_key=(k,))) draws
_M32 = 0xFFFFFFFF
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = 0xCA01F9DD, 0x4973F715
_M128 = (1 << 128) - 1
_PCG_MULT = (2549297995355413924 << 64) + 4865540595714422341


def _seed_words(n: int) -> list[int]:
    out = [] if n else [0]
    while n > 0:
        out.append(n & _M32)
        n >>= 32
    return out


def _spawn_states(seed: int, ks: np.ndarray) -> np.ndarray:
    """``SeedSequence(seed, spawn_key=(k,)).generate_state(4, np.uint64)`` of every k
    (0 ≤ k < 2³²), as rows."""
    run = _seed_words(int(seed))
    run += [0] * max(0, 4 - len(run))  # padded to the pool when there is a spawn key
    n = ks.shape[0]
    entropy = [np.full(n, w, dtype=np.uint32) for w in run] + [ks.astype(np.uint32)]
    hc = [_INIT_A]

    def hashmix(v):
        v = v ^ np.uint32(hc[0])
        hc[0] = (hc[0] * _MULT_A) & _M32
        v = v * np.uint32(hc[0])
        return v ^ (v >> np.uint32(16))

    def mix(x, y):
        r = np.uint32(_MIX_L) * x - np.uint32(_MIX_R) * y
        return r ^ (r >> np.uint32(16))

    with np.errstate(over="ignore"):
        pool = [hashmix(entropy[i]) for i in range(4)]
        for src in range(4):
            for dst in range(4):
                if src != dst:
                    pool[dst] = mix(pool[dst], hashmix(pool[src]))
        for src in range(4, len(entropy)):
            for dst in range(4):
                pool[dst] = mix(pool[dst], hashmix(entropy[src]))
        hb = _INIT_B
        words = []
        for i in range(8):
            v = pool[i % 4] ^ np.uint32(hb)
            hb = (hb * _MULT_B) & _M32
            v = v * np.uint32(hb)
            words.append(v ^ (v >> np.uint32(16)))
    return np.stack([words[2 * j].astype(np.uint64)
                     | (words[2 * j + 1].astype(np.uint64) << np.uint64(32))
                     for j in range(4)], axis=1)


def _pcg64_state(row) -> dict:
    """PCG64's state seeded by a SeedSequence whose ``generate_state(4, uint64)`` is row."""
    s = (int(row[0]) << 64) | int(row[1])
    inc = ((((int(row[2]) << 64) | int(row[3])) << 1) | 1) & _M128
    state = (((inc + s) & _M128) * _PCG_MULT + inc) & _M128  # two LCG steps from 0
    return {"bit_generator": "PCG64", "state": {"state": state, "inc": inc},
            "has_uint32": 0, "uinteger": 0}


def _draws(dists, bases: dict, seed: int, start: int, stop: int) -> np.ndarray:
    """The draws of samples start … stop − 1 (a row each, a column per distribution), as
    :func:`sample_variant` draws them: each sample's generator state made here is checked
    against numpy's own on the first sample (numpy's then makes every one if they differ)."""
    ks = np.arange(start, stop, dtype=np.int64)
    out = np.empty((len(ks), len(dists)))
    if len(ks) == 0:
        return out
    states = _spawn_states(seed, ks) if stop <= 2**32 else None
    ours = states is not None and _pcg64_state(states[0]) == np.random.PCG64(
        np.random.SeedSequence(seed, spawn_key=(start,))).state
    bg = np.random.PCG64(0)
    gen = np.random.Generator(bg)
    for j, k in enumerate(ks.tolist()):
        if ours:
            bg.state = _pcg64_state(states[j])
            rng = gen
        else:  # pragma: no cover - another numpy's seeding
            rng = sample_rng(seed, k)
        out[j] = [d.draw(rng, bases[d.key]) for d in dists]
    return out
    bg = np.random.PCG64(0)
    gen = np.random.Generator(bg)
    bounded = stop <= 2**32
    states = _spawn_states(seed, ks) if bounded else None
    for j in range(len(ks)):
        if bounded:
            bg.state = _pcg64_state(states[j])
            rng = gen
        else:  # pragma: no cover - past MAX_SAMPLES
            rng = sample_rng(seed, int(ks[j]))
        out[j] = [d.draw(rng, bases[d.key]) for d in dists]
        if j == 0:
            rng = sample_rng(seed, int(ks[0]))
            if out[0].tolist() != [d.draw(rng, bases[d.key]) for d in dists]:
                bounded = False  # pragma: no cover - another numpy's SeedSequence
    return out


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
