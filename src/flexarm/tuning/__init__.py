"""Tuning a scenario's gains (``flexarm tune``): Optuna's CMA-ES over scenario keys.

:mod:`.space` (``--param`` ranges), :mod:`.expr` (the safe objective expression),
:mod:`.robust` (uncertainty sets and their aggregates), :mod:`.study` (the Optuna study,
one batch of runs per trial, resumable), :mod:`.outputs` (files and figures),
:mod:`.recipes` (shipped problems such as ``paper-claims``). Optuna and cmaes are the
extra ``tune``.
"""
