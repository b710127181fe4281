"""Controllers side by side on one scenario: the paper's evaluation for any controller.

:func:`compare` runs every named controller (built in, or registered under the entry-point
group ``flexarm.controllers``) through

* the scenario **as given** (the metrics and verdict of ``flexarm run --json``);
* the paper's **nominal runs**: the scenario at each contact ratio λ of
  :data:`flexarm.scenarios.PAPER_RUNS` (0.7, 0.8);
* with ``robustness``, the **§6.2–6.5 battery** (:data:`flexarm.studies.paper.PAPER_STUDIES`):
  the true plant perturbed, each controller keeping its design model (the scenario's
  ``controller.nominal``, :func:`flexarm.io.perturber.perturb`);
* with ``mc = N``, a **Monte Carlo** over the true plant (uniform relative perturbations in
  the battery's ranges, :data:`MC_RANGES`), one :func:`~flexarm.sim.batch.simulate_batch`
  per controller.

A controller is named (registered) or given as an object — a compiled controller, or any
Python controller with ``step(k, t, y) -> u`` (a trained policy,
:class:`flexarm.envs.policy.PolicyController`), run by the Python loop; an object is used
as given in every run (it is not redesigned per plant), is labelled by its ``label``
attribute (else its class name) and cannot take part in the batched Monte Carlo.

Every named controller is designed on the scenario's design plant by its ``for_plant`` with the
scenario's **task** (:data:`TASK_FIELDS`: the force set-point F_d and the reference θd(t) of
``[controller]``); its other parameters are its own defaults, overridden by ``params``. A
controller must have ``desired_force`` and ``trajectory`` attributes (the metrics read
them). Measures (spec §6, :mod:`flexarm.studies.paper`):

* worst-case deviation — max over the battery's perturbed runs of
  max |θt − θt,nominal| before the first contact of either run [deg], the nominal run being
  the one with the same F_d and the unperturbed plant;
* fraction diverged — runs that did not complete / runs (battery, and MC separately).
"""

from __future__ import annotations

import inspect
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..analysis.metrics import paper_metrics
from ..analysis.verdict import run_verdict
from ..control.registry import controller_class
from ..errors import ParameterError
from ..io.perturber import perturb
from ..params import DEG_PER_RAD
from ..io.scenario import apply_overrides, format_value, run_options, run_summary
from ..plant.layout import NY
from ..scenarios import PAPER_RUNS
from ..sim.batch import simulate_batch
from ..sim.engine import simulate
from ..studies.paper import PAPER_STUDIES
from ..studies.sweep import base_value

__all__ = ["DEFAULT_CONTROLLERS", "MC_RANGES", "TABLE_COLUMNS", "TASK_FIELDS", "Comparison",
           "build_controller", "compare"]

#: the controllers compared when none is named
DEFAULT_CONTROLLERS = ("apidsmc", "apidsmc-no-do", "apidsmc-fixed", "rigid-impedance",
                       "explicit-force")
#: what a scenario's ``[controller]`` says about the task, given to every controller
TASK_FIELDS = ("desired_force", "trajectory")
#: Monte Carlo over the true plant: key → ± relative range [%] (the §6.2–6.5 ranges)
MC_RANGES = {"plant.environment.stiffness": 10.0, "plant.environment.damping": 10.0,
             "plant.link.tip_mass": 50.0, "plant.motor.inertia": 20.0,
             "plant.motor.viscous_friction": 20.0}
#: the comparison table's columns (after controller and run)
TABLE_COLUMNS = ("e_p_deg", "e_f_N", "rmsv_V", "u_max_V", "time_saturated_s",
                 "force_error_final_pct", "worst_deviation_deg", "fraction_diverged")


def _accepts(cls, name: str) -> bool:
    fields = getattr(cls, "model_fields", None)
    if fields is not None:
        return name in fields
    params = inspect.signature(cls).parameters
    return name in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def build_controller(name: str, scenario, **params):
    """Controller ``name`` designed on ``scenario``'s design plant for its task."""
    cls = controller_class(name)
    task = {k: getattr(scenario.controller, k) for k in TASK_FIELDS if _accepts(cls, k)}
    try:
        c = cls.for_plant(scenario.nominal, **{**task, **params})
    except TypeError as exc:
        raise ParameterError(f"controller {name!r}: {exc}") from None
    missing = [k for k in TASK_FIELDS if getattr(c, k, None) is None]
    if missing:
        raise ParameterError(f"controller {name!r} ({cls.__name__}) has no {missing}: "
                             "flexarm compare gives every controller the scenario's task, add "
                             "these fields (see docs/controllers.md)")
    if type(c).step_function is None:
        raise ParameterError(f"controller {name!r} ({cls.__name__}) has no compiled "
                             "step_function")
    return c


def _is_compiled(controller) -> bool:
    return getattr(type(controller), "step_function", None) is not None


def _label(entry) -> str:
    """A compared controller's name: the registered name, or a controller object's
    ``label`` (else its class name)."""
    if isinstance(entry, str):
        return entry
    return str(getattr(entry, "label", None) or type(entry).__name__)


def _method(controller) -> str:
    return "compiled" if _is_compiled(controller) else "python"


def _check_first_step(name: str, controller, scenario) -> None:
    """One step from Python at rest: a controller whose step returns NaN is refused here."""
    if _is_compiled(controller):
        stepper = controller.stepper(scenario.plant, scenario.sim)
    elif callable(getattr(controller, "step", None)):
        stepper = controller
        if callable(getattr(controller, "reset", None)):
            controller.reset()
    else:
        raise ParameterError(f"controller {name!r}: {type(controller).__name__} is neither a "
                             "registered name, a compiled controller nor an object with "
                             "step(k, t, y) -> u")
    u = float(stepper.step(0, 0.0, np.zeros(NY)))
    if not math.isfinite(u):
        raise ParameterError(f"controller {name!r}: its step returned u = {u!r} at k = 0, "
                             "t = 0 s (arm at rest): a controller must return a finite voltage")


@dataclass
class ControllerRuns:
    """Everything one controller did."""

    name: str
    controller: object
    summary: dict                       # the scenario as given, as `flexarm run --json`
    result: object                      # its SimulationResult (traces)
    nominal: dict[float, dict]          # λ → metrics dict
    robustness: dict | None = None      # battery summary
    mc: dict | None = None              # MC metrics arrays and fraction diverged


@dataclass
class Comparison:
    """The outcome of :func:`compare`."""

    scenario: object
    runs: dict[str, ControllerRuns] = field(default_factory=dict)

    def table(self):
        """One row per (controller, run): its status, the nominal runs' metrics with the
        controller's battery measures (NaN when not run). The metrics of a run that did not
        complete are NaN: its windows were cut short, and a force error of 0 over a window
        never reached is not a result (the JSON keeps the partial values with the status)."""
        import pandas as pd

        rows = []
        for name, cr in self.runs.items():
            rob = cr.robustness or {}
            for run, m in [("as given", cr.summary), *((f"λ = {lam:g}", m)
                                                       for lam, m in cr.nominal.items())]:
                status = str(m.get("status", ""))
                row = {"controller": name, "run": run, "status": status}
                for k in TABLE_COLUMNS[:6]:
                    row[k] = _num(m.get(k)) if status == "completed" else float("nan")
                row["worst_deviation_deg"] = _num(rob.get("worst_deviation_deg"))
                row["fraction_diverged"] = _num(rob.get("fraction_diverged"))
                if cr.mc is not None:
                    row["mc_fraction_diverged"] = cr.mc["fraction_diverged"]
                rows.append(row)
        return pd.DataFrame(rows)

    def to_json(self) -> dict:
        """{controller name: the `flexarm run --json` keys for the scenario as given, plus
        ``nominal_runs`` (λ → metrics), ``robustness`` and ``monte_carlo`` when run}."""
        out = {}
        for name, cr in self.runs.items():
            d = dict(cr.summary)
            d["nominal_runs"] = {f"{lam:g}": m for lam, m in cr.nominal.items()}
            if cr.robustness is not None:
                d["robustness"] = {k: v for k, v in cr.robustness.items() if k != "runs"}
            if cr.mc is not None:
                d["monte_carlo"] = {"n": cr.mc["n"], "fraction_diverged":
                                    cr.mc["fraction_diverged"],
                                    "median": cr.mc["median"], "worst": cr.mc["worst"]}
            out[name] = d
        return out


def _num(x) -> float:
    return float("nan") if x is None else float(x)


def _paper_metrics(scenario, result):
    return paper_metrics(result, t_c=scenario.metrics.t_c, t_p=scenario.metrics.t_p,
                         t_f=scenario.sim.duration,
                         desired_force=scenario.controller.desired_force)


def _metrics(scenario, result) -> dict:
    return _paper_metrics(scenario, result).to_dict()


def _summary(scenario, controller, result) -> dict:
    """The record `flexarm run --json` prints (:func:`flexarm.io.scenario.run_summary`), of
    ``controller`` on ``scenario``: its verdict judged with that controller (λ̂ only for
    one that estimates it)."""
    s = scenario.model_copy(update={"controller": controller})
    metrics = _paper_metrics(scenario, result)
    return run_summary(s, result, metrics, run_verdict(s, result, metrics))


def _with(scenario, overrides):
    return perturb(scenario, list(overrides)) if overrides else scenario


def _battery(scenario):
    """[(study, label, overrides, group key, is nominal)] of the §6.2–6.5 battery."""
    out = []
    for study in PAPER_STUDIES.values():
        if not study.perturb:
            continue
        bases = {k: float(base_value(scenario, k)) for k, _ in study.perturb}
        for gvals in itertools.product(*(v for _, v in study.groups)):
            group = tuple(f"{k}={format_value(v)}" for (k, _), v in zip(study.groups, gvals,
                                                                          strict=True))
            for pvals in itertools.product(*(v for _, v in study.perturb)):
                pert = tuple(f"{k}={format_value(bases[k] * (1 + p / 100))}"
                             for (k, _), p in zip(study.perturb, pvals, strict=True) if p)
                label = ", ".join([*group, *(f"{k} {p:+g} %" for (k, _), p in
                                             zip(study.perturb, pvals, strict=True) if p)])
                out.append((study.name, label or "nominal", group + pert,
                            (study.name, group), not pert))
    return out


def _deviation(a, b) -> float:
    """max |θt − θt,nominal| [deg] before the first contact of either run."""
    end = min(next((e.time for e in r.events if e.kind == "contact"), math.inf)
              for r in (a, b))
    n = min(len(a.t), len(b.t))
    mask = np.asarray(a.t[:n]) < end
    if not mask.any():
        return float("nan")
    d = np.abs(np.asarray(a["tip_angle"][:n]) - np.asarray(b["tip_angle"][:n]))[mask]
    return float(np.max(d)) * DEG_PER_RAD


def _design(entry, scenario, params):
    """The controller of ``entry`` for ``scenario``: a registered name is designed on the
    scenario's model (:func:`build_controller`); a controller object is used as given (a
    fixed controller, e.g. a trained policy, is not redesigned per plant)."""
    return build_controller(entry, scenario, **params) if isinstance(entry, str) else entry


def _robustness(entry, scenario, params) -> dict:
    runs = []
    nominal_of = {}
    battery = _battery(scenario)
    for study, label, overrides, group, is_nominal in battery:
        s = _with(scenario, overrides)
        c = _design(entry, s, params)
        r = simulate(s.plant, c, s.sim, method=_method(c), **run_options(s))
        m = _metrics(s, r)
        runs.append({"study": study, "label": label, "group": group, "result": r,
                     "perturbed": not is_nominal, **m})
        if is_nominal:
            nominal_of[group] = r
    for x in runs:
        x["deviation_deg"] = _deviation(x["result"], nominal_of[x["group"]])
    perturbed = [x for x in runs if x["perturbed"]]
    dev = np.array([x["deviation_deg"] for x in perturbed], dtype=float)
    ferr = np.array([abs(_num(x["force_error_final_pct"])) for x in runs], dtype=float)
    diverged = sum(x["status"] != "completed" for x in runs)
    worst = int(np.nanargmax(dev)) if np.isfinite(dev).any() else None
    return {"n_runs": len(runs), "fraction_diverged": diverged / len(runs),
            "worst_deviation_deg": None if worst is None else float(dev[worst]),
            "worst_deviation_at": None if worst is None else perturbed[worst]["label"],
            "worst_force_error_pct": float(np.nanmax(ferr)) if np.isfinite(ferr).any()
            else None,
            "runs": [{k: v for k, v in x.items() if k not in ("result", "group")}
                     for x in runs]}


def mc_plants(scenario, n: int, seed: int = 0):
    """n true plants drawn around the scenario's: sample k from SeedSequence(seed, (k,))."""
    bases = {k: float(base_value(scenario, k)) for k in MC_RANGES}
    plants = []
    for k in range(n):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,)))
        over = [f"{key}={format_value(bases[key] * (1 + rng.uniform(-p, p) / 100))}"
                for key, p in MC_RANGES.items()]
        plants.append(_with(scenario, over).plant)
    return plants


def _monte_carlo(controller, scenario, plants) -> dict:
    r = simulate_batch(plants, controller, scenario.sim,
                       initials=[scenario.initial] * len(plants),
                       sensors=[scenario.sensors] * len(plants),
                       metric_windows=(scenario.metrics.t_c, scenario.metrics.t_p))
    keys = ("e_p_deg", "e_f_N", "rmsv_V", "u_max_V", "force_error_final_pct")
    arrays = {k: np.asarray(r.metrics[k], dtype=float) for k in keys}
    ok = r.status == "completed"

    def stat(f):
        return {k: (float(f(v[ok])) if ok.any() else None) for k, v in arrays.items()}

    return {"n": len(plants), "fraction_diverged": float(np.mean(~ok)), "metrics": arrays,
            "status": r.status, "median": stat(np.median),
            "worst": stat(lambda v: np.max(np.abs(v)))}


#: the most Monte Carlo samples of ``compare(mc=…)`` (each controller's are one batch in
#: memory: their plants and rows; ``flexarm mc`` streams larger studies in chunks)
MAX_MC = 100_000


def compare(scenario, names=DEFAULT_CONTROLLERS, *, robustness: bool = False, mc: int = 0,
            seed: int = 0, params: dict[str, dict] | None = None, progress=None,
            on_ready=None) -> Comparison:
    """Run every controller in ``names`` on ``scenario`` (see the module docstring).

    ``params`` maps a controller name to parameter overrides; ``progress`` is called with
    a line of text per stage. Every controller is built and checked (one step at rest)
    before anything runs: an unknown name or a broken controller is one ParameterError;
    ``on_ready()`` is then called (e.g. to check an output directory) before the runs.
    """
    entries = {_label(e): e for e in names}  # a controller object by its label
    names = list(entries)
    if not names:
        raise ParameterError("compare: no controller named (valid: any of "
                             "`flexarm.control.registry.available()`)")
    if isinstance(mc, bool) or not isinstance(mc, int) or not 0 <= mc <= MAX_MC:
        raise ParameterError(f"compare: mc = {mc!r}: valid range 0 ≤ mc ≤ {MAX_MC} (the "
                             "samples of every controller are held in one batch; for more, "
                             "run flexarm mc per controller)")
    params = params or {}
    unknown = sorted(set(params) - set(names))
    if unknown:
        raise ParameterError(f"compare: parameters given for {unknown}, not among the "
                             f"controllers compared {names}")
    for n, e in entries.items():
        if not isinstance(e, str) and params.get(n):
            raise ParameterError(f"compare: parameters given for {n!r}, a controller object "
                                 "(they go to a registered controller's design)")
    controllers = {n: _design(e, scenario, params.get(n, {})) for n, e in entries.items()}
    for n, c in controllers.items():
        _check_first_step(n, c, scenario)
        if mc and not _is_compiled(c):
            raise ParameterError(f"compare: controller {n!r} is a Python controller; the "
                                 "Monte Carlo (mc) runs compiled controllers in one batch: "
                                 "leave mc = 0 for it")
    if on_ready is not None:
        on_ready()
    say = progress or (lambda line: None)
    plants = mc_plants(scenario, mc, seed) if mc else None
    out = Comparison(scenario=scenario)
    for n, c in controllers.items():
        say(f"{n}: the scenario as given")
        result = simulate(scenario.plant, c, scenario.sim, method=_method(c),
                          **run_options(scenario))
        cr = ControllerRuns(name=n, controller=c, summary=_summary(scenario, c, result),
                            result=result, nominal={})
        for lam in sorted(PAPER_RUNS, reverse=True):
            s = apply_overrides(scenario, [f"plant.environment.contact_ratio={lam!r}"])
            cl = _design(entries[n], s, params.get(n, {}))
            r = simulate(s.plant, cl, s.sim, method=_method(cl), **run_options(s))
            cr.nominal[lam] = _metrics(s, r)
        if robustness:
            say(f"{n}: the §6.2–6.5 battery")
            cr.robustness = _robustness(entries[n], scenario, params.get(n, {}))
        if plants is not None:
            say(f"{n}: Monte Carlo, {mc} plants")
            cr.mc = _monte_carlo(c, scenario, plants)
        out.runs[n] = cr
    return out
