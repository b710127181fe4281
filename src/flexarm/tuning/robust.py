"""The uncertainty set of a robust objective and how its runs are aggregated.

The set is the nominal run (the true plant as designed) followed by perturbed true plants
(the controller keeps its model, :func:`flexarm.io.design.perturb`): Monte Carlo samples of
``--dist`` distributions (the syntax and seeding of ``flexarm mc``,
:func:`flexarm.studies.montecarlo.mc_plan`) and/or the corners of the paper's studies
(:data:`flexarm.studies.paper.PAPER_STUDIES`, each relative change taken on *this*
scenario's values). Aggregates over the perturbed runs: ``worst`` (the maximum), ``mean``,
``cvar90`` (the mean of the worst 10 %, at least one run).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..errors import ParameterError
from ..studies.runner import Variant

__all__ = ["AGGREGATES", "CORNER_SETS", "aggregate", "corner_variants", "uncertainty_set"]

AGGREGATES = ("worst", "cvar90", "mean")
#: ``--corners`` names: a set of the paper's studies
CORNER_SETS = {"paper": ("environment", "payload", "motor", "payload-motor"),
               "paper-claims": ("payload", "motor", "payload-motor")}
NOMINAL = Variant(overrides=(), label="nominal")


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
    from ..studies.paper import PAPER_STUDIES
    from ..studies.sweep import base_value, format_value

    if isinstance(names, str):
        if names in CORNER_SETS:
            names = CORNER_SETS[names]
        else:
            names = [n.strip() for n in names.split(",") if n.strip()]
    out: list[Variant] = []
    seen: set[tuple] = set()
    for name in names:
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
                    continue
                seen.add(ident)
                label = f"{study.section} " + ", ".join(
                    f"{k.rsplit('.', 1)[-1]} {p:+g}%" for k, p in rel.items() if p) + (
                    (" " if any(rel.values()) else "") +
                    ", ".join(f"{k.rsplit('.', 1)[-1]}={v:g}" for k, v in group.items()))
                params = {**{k + ":pct": p for k, p in rel.items()}, **group}
                out.append(Variant(overrides=tuple(f"{k}={format_value(v)}"
                                                   for k, v in over.items()),
                                   params=params, label=label.strip()))
    return out


def uncertainty_set(base, *, dists=(), samples: int = 0, seed: int = 0,
                    corners=None) -> list[Variant]:
    """Nominal run first, then the Monte Carlo samples, then the paper's corners."""
    variants = [NOMINAL]
    if dists:
        if samples < 1:
            raise ParameterError(f"--robust-samples {samples}: valid range ≥ 1 with --dist")
        from ..studies.montecarlo import mc_plan

        variants += list(mc_plan(base, list(dists), samples=samples, seed=seed).variants)
    elif samples:
        raise ParameterError("--robust-samples without --dist: give the distributions "
                             "(--dist 'plant.link.tip_mass=rel(50%)')")
    if corners:
        variants += corner_variants(base, corners)
    return variants
