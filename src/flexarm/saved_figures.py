"""Figures of saved outputs (``flexarm plot FILE``): a result file or a study directory.

==========================  ====================================================================
what                        figures (``name`` → :class:`~matplotlib.figure.Figure`)
==========================  ====================================================================
result file (``.nc``)       ``fig7``, ``fig8``, ``fig9`` of :mod:`flexarm.figures.runs` (those whose
                            signals the run has: a PD run has no λ̂ or gains)
sweep directory             ``sweep-<metric>`` (:func:`flexarm.figures.studies.sweep_figure`)
Monte Carlo directory       ``mc-<metric>``: histogram and ECDF (``mc_figure``, same module)
paper study directory       ``study-<metric>`` over its perturbed keys, and its paper figure
                            (Figs. 10–14) when the directory kept traces
==========================  ====================================================================

A study directory is recognised by its ``manifest.json`` and its ``kind`` (``sweep``, ``mc``,
``paper``: one drawer each in :data:`STUDY_DRAWERS`); anything else is refused with a
:class:`~flexarm.errors.ParameterError` naming what it is and what is expected.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .errors import ParameterError
from .figures.studies import check_metrics, mc_figure, sweep_figure
from .io.results import read_run, scenario_of
from .studies.runner import _read_netcdf, read_table

__all__ = ["STUDY_DRAWERS", "SavedRun", "figures_of"]

#: suffixes of a result file (as ``flexarm run -o`` reads them)
RESULT_SUFFIXES = (".nc", ".nc4", ".netcdf")


class SavedRun:
    """A run read back from its result file, seen as a result by :mod:`flexarm.figures.runs`:
    ``t``, ``run[name]``, ``plant``, ``controller`` (from the stored scenario) and the first
    contact from the stored events."""

    def __init__(self, ds, scenario):
        self._ds = ds
        self.scenario = scenario
        self.plant, self.controller = scenario.plant, scenario.controller
        names = set(ds.data_vars)
        self.signals = {n: ds[n] for n in names if "time" in ds[n].dims}
        self.internals: dict = {}

    @property
    def t(self) -> np.ndarray:
        return np.asarray(self._ds["time"])

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.signals:
            raise KeyError(f"{name!r} is not a signal of this result file")
        return np.asarray(self._ds[name])

    def has(self, *names: str) -> bool:
        return all(n in self.signals for n in names)

    @property
    def contact_time(self) -> float:
        ds = self._ds
        if "event_kind" not in ds or ds.sizes.get("event", 0) == 0:
            return float("nan")
        attrs = ds["event_kind"].attrs
        meanings = str(attrs.get("flag_meanings", "")).split()
        codes = dict(zip(meanings, np.asarray(attrs.get("flag_values", [])).tolist(),
                         strict=False))
        if "contact" not in codes:
            return float("nan")
        times = np.asarray(ds["event_time"])[np.asarray(ds["event_kind"]) == codes["contact"]]
        return float(times[0]) if times.size else float("nan")


#: run figures: name → (function of :mod:`flexarm.figures.runs`, signals it needs)
RUN_FIGURES = {
    "fig7": ("fig7", ("tip_angle", "contact_force", "coupling_torque", "sigma",
                      "applied_voltage")),
    "fig8": ("fig8", ("lambda_hat",)),
    "fig9": ("fig9", ("K_P", "K_I", "K_D")),
}


def run_figures(path: Path, metrics: Sequence[str] | None = None) -> dict:
    from .figures import runs as plots  # deferred: pydantic

    if metrics:
        raise ParameterError(f"--metric {', '.join(metrics)}: a result file has no study "
                             "metrics (--metric is for study directories)")
    ds = read_run(path)
    run = SavedRun(ds, scenario_of(ds, source=str(path)))
    figures = {name: getattr(plots, fn)(run) for name, (fn, needs) in RUN_FIGURES.items()
               if run.has(*needs)}
    if not figures:
        needed = sorted({s for _, names in RUN_FIGURES.values() for s in names})
        raise ParameterError(f"{path}: the run has none of the signals the figures need "
                             f"({', '.join(needed)})")
    return figures


# --------------------------------------------------------------------------- studies
def _base_scenario(manifest: dict):
    """The study's base scenario from its manifest (``None`` if not recorded)."""
    import tomllib

    from .io.resolve import scenario_from_dict  # deferred: numba

    text = manifest.get("base_scenario_toml")
    if not text:
        return None
    return scenario_from_dict(tomllib.loads(text), source="manifest.json (base_scenario_toml)")


def _sweep(directory: Path, manifest: dict, table, metrics, base) -> dict:
    config = manifest.get("config", {})
    keys = [a["key"] for a in config.get("axes", [])]
    return {f"sweep-{m}": sweep_figure(table, keys, m, mode=config.get("mode", "grid"),
                                       base=base) for m in metrics}


def _mc(directory: Path, manifest: dict, table, metrics, base) -> dict:
    return {f"mc-{m}": mc_figure(table, m, base=base) for m in metrics}


def _paper(directory: Path, manifest: dict, table, metrics, base) -> dict:
    from .studies.paper import PAPER_STUDIES, _add_measures, _figures  # deferred: numba

    config = manifest.get("config", {})
    # the perturbed keys first (the heatmap's axes), then the groups (e.g. F_d: averaged)
    keys = [k for k, _ in config.get("perturb", [])] + [k for k, _ in config.get("groups", [])]
    keys = [k for k in keys if table[k].nunique() > 1] or keys[:1]
    figures = {f"study-{m}": sweep_figure(table, keys, m, base=base,
                                          title=f"{manifest.get('name')} study: {m}")
               for m in metrics}
    traces_dir = directory / "traces"
    study = PAPER_STUDIES.get(str(config.get("study")))
    if study is not None and traces_dir.is_dir() and any(traces_dir.glob("part-*.nc")):
        import xarray as xr

        traces = xr.concat([_read_netcdf(p) for p in sorted(traces_dir.glob("part-*.nc"))],
                           dim="run")
        figures.update(_figures(study, _add_measures(table, traces, study), traces, base))
    return figures


#: study kind (the manifest's ``kind``) → drawer(directory, manifest, table, metrics, base)
STUDY_DRAWERS: dict[str, Callable] = {"sweep": _sweep, "mc": _mc, "paper": _paper}


def study_figures(directory: Path, metrics: Sequence[str] | None = None) -> dict:
    path = directory / "manifest.json"
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ParameterError(f"{path}: unreadable study manifest ({exc})") from None
    kind = manifest.get("kind")
    if kind not in STUDY_DRAWERS:
        raise ParameterError(f"{directory}: study kind {kind!r} has no figures; valid kinds "
                             f"are {', '.join(STUDY_DRAWERS)}")
    table = read_table(directory)
    return STUDY_DRAWERS[kind](directory, manifest, table, check_metrics(table, metrics),
                               _base_scenario(manifest))


def figures_of(path, metrics: Sequence[str] | None = None) -> dict:
    """The figures of a result file (``.nc``) or a study directory (see the module's table)."""
    path = Path(path)
    if path.is_dir():
        if not (path / "manifest.json").is_file():
            raise ParameterError(f"{path}: a directory but not a study directory (no "
                                 "manifest.json); expected a result file (.nc) or the output "
                                 "directory of flexarm sweep, mc or study")
        return study_figures(path, metrics)
    if path.suffix.lower() in RESULT_SUFFIXES:
        return run_figures(path, metrics)
    if not path.exists():
        raise ParameterError(f"{path}: does not exist; expected a result file (.nc) or a "
                             "study directory")
    raise ParameterError(f"{path}: unknown file type {path.suffix or '(no suffix)'!r}; expected "
                         "a result file (.nc, flexarm run -o x.nc) or a study directory "
                         "(flexarm sweep, mc or study -o DIR)")
