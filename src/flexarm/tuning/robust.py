"""The uncertainty set of a robust objective and how its runs are aggregated.

The set is the nominal run (the true plant as designed) followed by perturbed true plants
(the controller keeps its model, :func:`flexarm.io.perturber.perturb`): Monte Carlo samples of
``--dist`` distributions (the syntax and seeding of ``flexarm mc``,
:func:`flexarm.studies.montecarlo.mc_plan`) and/or the corners of the paper's studies
(:data:`flexarm.studies.paper.PAPER_STUDIES`, each relative change taken on *this*
scenario's values). Aggregates over the perturbed runs: ``worst`` (the maximum), ``mean``,
``cvar90`` (the mean of the worst 10 %, at least one run).

A study in ``--corners`` may carry a scale, ``payload:0.7,motor:0.8``: its runs' objective
values are divided by it before the aggregate (a claim's bound: the aggregate is then the
worst fraction of its bound, ≤ 1 when every claim holds). A corner shared by two studies
keeps the smaller scale (the stricter bound).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np

from ..errors import ParameterError
from ..studies.runner import Variant

__all__ = ["AGGREGATES", "CORNER_SETS", "SCALE", "aggregate", "corner_variants",
           "uncertainty_set"]

AGGREGATES = ("worst", "cvar90", "mean")
#: ``--corners`` names: a set of the paper's studies
CORNER_SETS = {"paper": ("environment", "payload", "motor", "payload-motor"),
               "paper-claims": ("payload", "motor", "payload-motor")}
NOMINAL = Variant(overrides=(), label="nominal")
#: a variant's ``params`` key: its objective value is divided by this before the aggregate
SCALE = "objective_scale"


def _parse_corners(names) -> list[tuple[str, float | None]]:
    """``paper-claims`` / ``payload,motor`` / ``payload:0.7,motor:0.8`` → (study, scale)."""
    if not isinstance(names, str):
        return [(n, None) for n in names]
    if names in CORNER_SETS:
        return [(n, None) for n in CORNER_SETS[names]]
    out = []
    for item in (x.strip() for x in names.split(",")):
        if not item:
            continue
        name, sep, raw = item.partition(":")
        scale = None
        if sep:
            try:
                scale = float(raw)
            except ValueError:
                scale = float("nan")
            if not (math.isfinite(scale) and scale > 0):
                raise ParameterError(f"--corners {item!r}: the scale {raw.strip()!r} is not "
                                     "a number > 0 (STUDY:SCALE, e.g. payload:0.7)")
        out.append((name.strip(), scale))
    return out


def aggregate(values, how: str) -> float:
    """Aggregate per-run objective values (NaN — a run without a value — is the worst)."""
    if how not in AGGREGATES:
        raise ParameterError(f"--robust {how!r}: valid values are {', '.join(AGGREGATES)}")
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return float("nan")
    if np.isnan(v).any():
        return float("nan")
    if how == "worst":
        return float(v.max())
    if how == "mean":
        return float(v.mean())
    k = max(1, math.ceil(0.1 * v.size))
    return float(np.sort(v)[-k:].mean())


def corner_variants(base, names) -> list[Variant]:
    """The perturbed runs (not the unperturbed one) of the named paper studies on ``base``."""
    from ..studies.paper import PAPER_STUDIES  # deferred: numba
    from ..io.scenario import format_value  # deferred: numba
    from ..studies.sweep import base_value  # deferred: numba

    out: list[Variant] = []
    seen: dict[tuple, int] = {}
    for name, scale in _parse_corners(names):
        if name not in PAPER_STUDIES or not PAPER_STUDIES[name].perturb:
            valid = [*CORNER_SETS, *(n for n, s in PAPER_STUDIES.items() if s.perturb)]
            raise ParameterError(f"--corners {name!r}: valid values are {', '.join(valid)} "
                                 "(or a comma-separated list of studies)")
        study = PAPER_STUDIES[name]
        keys = [k for k, _ in study.perturb]
        bases = {k: float(base_value(base, k)) for k in keys}
        for gvals in itertools.product(*(vals for _, vals in study.groups)):
            group = dict(zip([k for k, _ in study.groups], gvals, strict=True))
            for pvals in itertools.product(*(vals for _, vals in study.perturb)):
                rel = dict(zip(keys, pvals, strict=True))
                if all(p == 0.0 for p in rel.values()) and all(
                        base_value(base, k) == v for k, v in group.items()):
                    continue  # the nominal run itself
                over = {**group, **{k: bases[k] * (1.0 + p / 100.0) for k, p in rel.items()}}
                ident = tuple(sorted((k, round(float(v), 12)) for k, v in over.items()))
                if ident in seen:
                    i = seen[ident]
                    old = out[i].params.get(SCALE)
                    if scale is not None and (old is None or scale < old):
                        out[i] = replace(out[i], params={**out[i].params, SCALE: scale})
                    continue
                seen[ident] = len(out)
                label = f"{study.section} " + ", ".join(
                    f"{k.rsplit('.', 1)[-1]} {p:+g}%" for k, p in rel.items() if p) + (
                    (" " if any(rel.values()) else "") +
                    ", ".join(f"{k.rsplit('.', 1)[-1]}={v:g}" for k, v in group.items()))
                params = {**{k + ":pct": p for k, p in rel.items()}, **group}
                if scale is not None:
                    params[SCALE] = scale
                out.append(Variant(overrides=tuple(f"{k}={format_value(v)}"
                                                   for k, v in over.items()),
                                   params=params, label=label.strip()))
    return out


#: Monte Carlo samples of ``--dist`` when ``--robust-samples`` is not given: each trial
#: runs them all in one batch (with the nominal run), 16 draws cost about what one
#: 10-s run costs ten times over, and are enough for the worst case to move with the gains
DEFAULT_ROBUST_SAMPLES = 16


def uncertainty_set(base, *, dists=(), samples: int | None = None, seed: int = 0,
                    corners=None) -> list[Variant]:
    """Nominal run first, then the Monte Carlo samples (``samples`` of ``dists``; default
    :data:`DEFAULT_ROBUST_SAMPLES`), then the paper's corners."""
    variants = [NOMINAL]
    if dists:
        samples = DEFAULT_ROBUST_SAMPLES if samples is None else samples
        if samples < 1:
            raise ParameterError(f"--robust-samples {samples}: valid range ≥ 1 with --dist")
        from ..studies.montecarlo import mc_plan  # deferred: numba

        variants += list(mc_plan(base, list(dists), samples=samples, seed=seed).variants)
    elif samples:
        raise ParameterError("--robust-samples without --dist: give the distributions "
                             "(--dist 'plant.link.tip_mass=rel(50%)')")
    if corners:
        variants += corner_variants(base, corners)
    return variants
