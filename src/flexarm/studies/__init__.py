"""Robustness studies, sweeps and Monte Carlo over scenarios (paper §6.2–§6.6).

* :mod:`.paper` — the paper's named studies with their claims (:func:`run_paper_study`);
* :mod:`.sweep` — grid and one-at-a-time sweeps over scenario keys;
* :mod:`.montecarlo` — parameter distributions, one seed per sample, replay;
* :mod:`.runner` — chunks in the compiled batch kernel, Parquet parts, resume, Dask;
* :mod:`.figures` — Figs. 10–13 (and 14) from study traces;
* :mod:`.cli` — the ``study``, ``sweep`` and ``mc`` commands (:func:`.cli.register`).

Imports are lazy: ``import flexarm.studies`` loads nothing heavy.
"""

from __future__ import annotations

__all__ = ["PAPER_STUDIES", "mc_plan", "replay_sample", "run_paper_study", "run_plan",
           "sweep_plan"]


def __getattr__(name):
    if name in ("PAPER_STUDIES", "run_paper_study"):
        from . import paper  # deferred: numba
        return getattr(paper, name)
    if name in ("mc_plan", "replay_sample"):
        from . import montecarlo  # deferred: numba
        return getattr(montecarlo, name)
    if name == "sweep_plan":
        from .sweep import sweep_plan  # deferred: numba
        return sweep_plan
    if name == "run_plan":
        from .runner import run_plan  # deferred: numpy
        return run_plan
    raise AttributeError(f"module 'flexarm.studies' has no attribute {name!r}")
