"""Grey-box identification: the plant's parameters fitted to a log, with their uncertainty.

The log's voltage is replayed open loop (:class:`~flexarm.control.replay.VoltageReplay`,
zero-order hold on the log's grid) through the engine for candidate values of the chosen
scenario keys; SciPy's bounded ``least_squares`` (trust-region reflective) minimises

    Σ_s Σ_k w_s² ((ŷ_s(t_k; θ) − y_s(t_k)) / σ_s)²

over the chosen signals s, each scaled by its noise level σ_s (given, or estimated: from
the log's second differences for the first fit, then from the fit's own residuals for a
second, reweighted fit from the first's optimum). The parameters are searched as θ/θ₀
(θ₀ the scenario's value), so every column of the Jacobian is the signals' sensitivity to
a relative change; the columns are forward differences, one simulation each, run together
on the cores. The fit is continued over the horizon (:data:`HORIZONS`): first the log's
first eighth, then a third, then the whole, each stage from the last one's optimum — a
lightly damped link's oscillation fitted over a whole log has a local minimum for every
cycle its frequency is off, over a few cycles it has one (without this, 3 of 40 seeded
logs ended in one).

At the optimum θ̂, with J the Jacobian of the scaled residuals and s² = Σr²/(N − p):

    cov(θ̂) = s² (JᵀJ)⁻¹,   ci95 = θ̂ ± t₀.₉₇₅,N−p · se,

(the linearised, asymptotic intervals of ``nlgreyest``), and the fit per signal is
``100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖)`` % (the NRMSE fit of MATLAB's ``compare``). Residuals that
are not white (encoder quantisation follows the motion) make these intervals optimistic.

A parameter the log cannot determine is said, not returned: a Jacobian column near zero
(before the fit: the signals do not depend on it — the surface stiffness from a log
without contact), a correlation above :data:`MAX_CORRELATION` or a condition number above
:data:`MAX_CONDITION` (after it: only a combination is determined).
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_write
from ..errors import ParameterError
from ..io.results import write_text
from .log import MEASURED, ExperimentLog, read_log

__all__ = ["IdentifiabilityError", "Identification", "identify", "parse_parameter",
           "write_identification"]

#: |correlation| of two estimates above which only their combination is determined
MAX_CORRELATION = 0.99
#: condition number of the scaled Jacobian above which the estimates are not determined
MAX_CONDITION = 1e8
#: a Jacobian column below this fraction of the largest: the parameter is not in the log
MIN_SENSITIVITY = 1e-6
#: default search range: this factor below and above the scenario's value
DEFAULT_RANGE = 10.0
#: relative forward-difference step of the Jacobian columns (on θ/θ₀)
FD_STEP = 1e-6
#: the fewest simulations a fit may take (``max_evaluations``), and the default
DEFAULT_MAX_EVALUATIONS = 600
#: the continuation's horizons, as fractions of the log (the last is the whole log)
HORIZONS = (0.125, 0.35, 1.0)
#: a stage shorter than this many samples is skipped
MIN_STAGE_SAMPLES = 200


class IdentifiabilityError(ParameterError):
    """Parameters the log does not determine; ``problems`` one line each,
    ``identification`` the fit when it got that far (None before it)."""

    def __init__(self, problems: Sequence[str], identification=None):
        self.problems = tuple(problems)
        self.identification = identification
        super().__init__("; ".join(self.problems))


@dataclass(frozen=True)
class _Parameter:
    key: str                  # the scenario key as given (plant.link.tip_mass)
    path: tuple[str, ...]     # under the plant: ("link", "tip_mass")
    start: float              # θ₀, the scenario's value
    low: float
    high: float


def parse_parameter(text: str) -> tuple[str, float | None, float | None]:
    """``KEY`` or ``KEY=LOW:HIGH`` → (key, low, high) (None: the default range)."""
    key, sep, raw = str(text).partition("=")
    key = key.strip()
    if not key:
        raise ParameterError(f"-p {text!r}: expected KEY or KEY=LOW:HIGH, e.g. "
                             "plant.link.tip_mass=1:4")
    if not sep:
        return key, None, None
    parts = raw.split(":")
    if len(parts) != 2:
        raise ParameterError(f"-p {text!r}: bounds are LOW:HIGH, e.g. plant.link.tip_mass=1:4")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise ParameterError(f"-p {text!r}: LOW and HIGH must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
        raise ParameterError(f"-p {text!r}: bounds must satisfy 0 < LOW < HIGH (finite)")
    return key, low, high


def _parameters(plant, params) -> list[_Parameter]:
    if isinstance(params, Mapping):
        items = [(k, *(v if v is not None else (None, None))) for k, v in params.items()]
    elif isinstance(params, str):
        items = [parse_parameter(params)]
    else:
        items = [parse_parameter(p) for p in params]
    if not items:
        raise ParameterError("identify: no parameter to fit (give -p KEY[=LOW:HIGH], e.g. "
                             "-p plant.link.tip_mass)")
    out, seen = [], set()
    table = plant.model_dump()
    for key, low, high in items:
        if key in seen:
            raise ParameterError(f"-p {key}: given twice")
        seen.add(key)
        parts = key.split(".")
        if parts[0] != "plant" or len(parts) < 2:
            raise ParameterError(f"-p {key}: identify fits the plant's keys (plant.…, e.g. "
                                 "plant.motor.inertia, plant.link.stiffness)")
        node = table
        for p in parts[1:]:
            if not isinstance(node, dict) or p not in node:
                raise ParameterError(f"-p {key}: not a key of the plant (valid under "
                                     f"{'.'.join(parts[:parts.index(p)])}: "
                                     f"{', '.join(node) if isinstance(node, dict) else '—'})")
            node = node[p]
        if isinstance(node, bool) or not isinstance(node, (int, float)) or not node > 0:
            raise ParameterError(f"-p {key}: its value {node!r} is not a positive number "
                                 "(identify fits positive physical parameters)")
        start = float(node)
        low = start / DEFAULT_RANGE if low is None else float(low)
        high = start * DEFAULT_RANGE if high is None else float(high)
        if not low <= start <= high:
            raise ParameterError(f"-p {key}={low!r}:{high!r}: the scenario's value {start!r} "
                                 "(the starting point) lies outside the bounds")
        out.append(_Parameter(key, tuple(parts[1:]), start, low, high))
    return out


def _with_values(plant, params: Sequence[_Parameter], values) -> Any:
    """``plant`` with each parameter's value set (validated: a bad value is a
    ParameterError naming the key)."""
    from ..params import PlantParams  # deferred: pydantic

    table = plant.model_dump()
    for p, v in zip(params, values, strict=True):
        node = table
        for part in p.path[:-1]:
            node = node[part]
        node[p.path[-1]] = float(v)
    return PlantParams(**table)


def noise_level(y: np.ndarray) -> float:
    """The white-noise std of a smoothly varying signal from its second differences:
    std(Δ²y)/√6 (Δ² of white noise of std σ has std σ√6; a smooth signal adds only
    T²ÿ)."""
    if y.size < 3:
        return 0.0
    return float(np.std(np.diff(y, n=2)) / math.sqrt(6.0))


def fit_percent(measured: np.ndarray, simulated: np.ndarray) -> float:
    """100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖): MATLAB ``compare``'s NRMSE fit [%] (−inf … 100)."""
    spread = np.linalg.norm(measured - measured.mean())
    if spread == 0.0:
        return float("nan")
    return float(100.0 * (1.0 - np.linalg.norm(measured - simulated) / spread))


@dataclass(frozen=True)
class Identification:
    """A fitted log. ``estimates``, ``stderr`` and ``ci95`` map each key as given to its
    value [SI], standard error and 95 % interval ``(low, high)``; ``correlation`` is the
    estimates' correlation matrix (rows and columns in ``keys`` order); ``fit_percent``
    the NRMSE fit per signal; ``noise`` the σ each signal's residuals were scaled by;
    ``scenario`` the scenario with the estimates in its plant (``identified.toml``);
    ``simulated`` its signals on the log's grid."""

    keys: tuple[str, ...]
    estimates: dict[str, float]
    stderr: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    correlation: np.ndarray
    fit_percent: dict[str, float]
    noise: dict[str, float]
    cost: float
    n_evaluations: int
    converged: bool
    message: str
    condition_number: float
    problems: tuple[str, ...]
    scenario: Any
    log: ExperimentLog
    simulated: dict[str, np.ndarray]
    starts: dict[str, float] = field(default_factory=dict)
    elapsed_s: float = 0.0

    def to_dict(self) -> dict:
        """The ``flexarm identify --json`` object."""
        def num(x):
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "estimates": {k: num(v) for k, v in self.estimates.items()},
            "stderr": {k: num(v) for k, v in self.stderr.items()},
            "ci95": {k: [num(a), num(b)] for k, (a, b) in self.ci95.items()},
            "fit_percent": {k: num(v) for k, v in self.fit_percent.items()},
            "cost": num(self.cost),
            "n_evaluations": self.n_evaluations,
            "converged": self.converged,
            "correlation": [[num(x) for x in row] for row in self.correlation],
            "condition_number": num(self.condition_number),
            "noise": {k: num(v) for k, v in self.noise.items()},
            "starts": {k: num(v) for k, v in self.starts.items()},
            "problems": list(self.problems),
            "message": self.message,
            "n_samples": len(self.log),
            "elapsed_s": self.elapsed_s,
        }

    def figure(self):
        """Measured beside simulated, and the residual, per fitted signal (a matplotlib
        Figure, no pyplot state)."""
        from matplotlib.figure import Figure

        names = list(self.fit_percent)
        fig = Figure(figsize=(8.0, 2.2 * len(names) + 0.6), layout="constrained")
        axes = fig.subplots(len(names), 2, squeeze=False, sharex=True,
                            gridspec_kw={"width_ratios": (2, 1)})
        t = self.log.t - self.log.t[0]
        for row, name in zip(axes, names, strict=True):
            y, yh = self.log.signals[name], self.simulated[name]
            row[0].plot(t, y, color="0.6", lw=2.6, label="log")
            row[0].plot(t, yh, color="C0", lw=1.0, label="identified model")
            row[0].set_ylabel(f"{name} [{MEASURED[name]}]")
            row[0].set_title(f"{name}: fit {self.fit_percent[name]:.2f} %", fontsize="medium")
            row[1].plot(t, y - yh, color="C3", lw=0.8)
            row[1].set_title("residual (log − model)", fontsize="medium")
        axes[0, 0].legend(fontsize="small", loc="best")
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        return fig


class _Model:
    """The log's simulation at θ = z·θ₀, and its scaled residuals."""

    def __init__(self, s, log: ExperimentLog, params, signals, sigma, weights):
        from ..control.replay import VoltageReplay  # deferred: numba
        from ..params import InitialState  # deferred: pydantic

        self.s, self.log, self.params, self.signals = s, log, params, tuple(signals)
        self.start = np.array([p.start for p in params])
        self.scale = np.array([weights.get(n, 1.0) / sigma[n] for n in self.signals])
        self._sim_settings = {**s.sim.model_dump(), "sample_time": log.sample_time,
                              "log_every": 1}
        self.set_horizon(len(log))
        init = s.initial.model_dump()  # at rest at the log's first angles
        if "motor_angle" in log.signals:
            init["motor_angle"] = float(log.signals["motor_angle"][0])
            init["tip_angle"] = init["motor_angle"]
        if "tip_angle" in log.signals:
            init["tip_angle"] = float(log.signals["tip_angle"][0])
        for name in ("motor_rate", "tip_rate"):
            if name in log.signals:
                init[name] = float(log.signals[name][0])
        self.initial = InitialState(**init)
        self.controller = VoltageReplay(voltage=log.voltage)
        self.measured = np.stack([log.signals[n] for n in self.signals])
        self.n_simulations = 0
        self._count = threading.Lock()
        self._executor = None
        self.failures: list[str] = []

    def set_horizon(self, n: int) -> None:
        """Fit the first ``n`` samples of the log (the continuation's stages)."""
        from ..params import SimSettings  # deferred: pydantic

        self.horizon = int(n)
        self.settings = SimSettings(
            **{**self._sim_settings, "duration": (self.horizon - 1) * self.log.sample_time})

    def simulate(self, z) -> dict[str, np.ndarray]:
        from ..sim.engine import simulate  # deferred: numba

        plant = _with_values(self.s.plant, self.params, np.asarray(z) * self.start)
        with self._count:
            self.n_simulations += 1
        res = simulate(plant, self.controller, self.settings, initial=self.initial)
        n = self.horizon
        out = {}
        for name in self.signals:
            y = np.asarray(res.signals[name], dtype=float)
            if y.size < n:  # a failed run: its last good value held (a large residual)
                if res.status != "completed" and len(self.failures) < 3:
                    at = dict(zip(self.keys, np.asarray(z) * self.start, strict=True))
                    self.failures.append(f"θ = {at}: {res.message}")
                y = np.concatenate([y, np.full(n - y.size, y[-1] if y.size else 0.0)])
            out[name] = y[:n]
        return out

    @property
    def keys(self):
        return [p.key for p in self.params]

    def residuals(self, z) -> np.ndarray:
        return self.scaled(self.simulate(z))

    def scaled(self, sim: dict[str, np.ndarray]) -> np.ndarray:
        """The scaled residuals of simulated signals ``sim`` (over the horizon)."""
        r = ((np.stack([sim[n] for n in self.signals]) - self.measured[:, :self.horizon])
             * self.scale[:, None])
        return r.ravel()

    def jacobian(self, z, r0=None) -> np.ndarray:
        """Forward differences of the scaled residuals in z (a column each; backwards at
        an upper bound)."""
        z = np.asarray(z, dtype=float)
        if r0 is None:
            r0 = self.residuals(z)
        hi = np.array([p.high for p in self.params]) / self.start
        steps = []
        for j in range(z.size):
            h = FD_STEP * max(1.0, abs(z[j]))
            steps.append(-h if z[j] + h > hi[j] else h)
        points = [z + h * np.eye(z.size)[j] for j, h in enumerate(steps)]
        # the columns as one batch: the compiled loop releases the GIL, so they run on
        # every core at once (each column its own simulation; the numbers do not depend
        # on the order)
        columns = list(self._pool().map(self.residuals, points))
        return np.stack([(c - r0) / h for c, h in zip(columns, steps, strict=True)], axis=1)

    def _pool(self):
        if self._executor is None:
            from concurrent.futures import ThreadPoolExecutor

            self._executor = ThreadPoolExecutor(max_workers=min(len(self.params),
                                                                os.cpu_count() or 1))
        return self._executor

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown()
            self._executor = None


def _noise(log: ExperimentLog, signals, given: Mapping[str, float] | None) -> dict:
    given = dict(given or {})
    for name, sigma in given.items():
        if name not in signals:
            raise ParameterError(f"--noise {name}: not a fitted signal (fitted: "
                                 f"{', '.join(signals)})")
        if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma > 0):
            raise ParameterError(f"--noise {name}={sigma!r}: valid range σ > 0 (in the "
                                 f"signal's unit, {MEASURED[name]})")
    out = {}
    for name in signals:
        if name in given:
            out[name] = float(given[name])
            continue
        y = log.signals[name]
        out[name] = max(noise_level(y), _noise_floor(y))
    return out


def _noise_floor(y: np.ndarray) -> float:
    """The least σ a signal is scaled by (a noise-free log): 1e-9 of its range."""
    return 1e-9 * max(float(np.ptp(y)), 1e-12)


def identify(log, scenario, params, *, signals: Sequence[str] | None = None,
             noise: Mapping[str, float] | None = None,
             weights: Mapping[str, float] | None = None, overrides=None,
             max_evaluations: int = DEFAULT_MAX_EVALUATIONS, check: bool = True) -> Identification:
    """Fit scenario keys of the plant to a log (``flexarm identify``).

    Parameters
    ----------
    log : path or ExperimentLog
        A CSV or ``.nc`` log (:func:`~flexarm.identification.log.read_log`).
    scenario : name, path or Scenario
        The model: its plant gives every value not fitted and the starting point of each
        fitted one; its ``[sim]`` the integration settings (the sample time is the log's).
    params : sequence of ``"KEY"`` / ``"KEY=LOW:HIGH"``, or a mapping key → (low, high)
        The plant's keys to fit (``plant.motor.inertia``, ``plant.friction.coulomb_torque``,
        ``plant.link.stiffness``, …); default bounds: a factor :data:`DEFAULT_RANGE` below
        and above the scenario's value.
    signals : names, optional
        The logged signals the residuals compare (default every one the log has).
    noise : mapping, optional
        σ per signal [its SI unit] (default: estimated, see the module docstring).
    weights : mapping, optional
        An extra factor on a signal's scaled residuals (default 1).
    check : bool
        Raise :class:`IdentifiabilityError` when a parameter is not determined (default);
        with False the result carries them in ``problems``.
    """
    from scipy.optimize import least_squares
    from scipy.special import stdtrit  # Student's t quantile (scipy.stats imports in ~1 s)

    from ..io.scenario import apply_overrides, scenario_of  # deferred: numba

    t0 = time.perf_counter()
    if not isinstance(log, ExperimentLog):
        log = read_log(log)
    s = scenario_of(scenario, overrides)
    chosen = list(signals) if signals else list(log.signals)
    for name in chosen:
        if name not in log.signals:
            raise ParameterError(f"--signals {name}: not in the log {log.source} (it has "
                                 f"{', '.join(log.signals)})")
    if not isinstance(max_evaluations, int) or not 10 <= max_evaluations <= 100_000:
        raise ParameterError(f"max_evaluations = {max_evaluations!r}: valid range "
                             "10 ≤ max_evaluations ≤ 100000")
    weights = dict(weights or {})
    for name, w in weights.items():
        if name not in chosen or not (isinstance(w, (int, float)) and math.isfinite(w) and w > 0):
            raise ParameterError(f"--weights {name}={w!r}: a fitted signal ({', '.join(chosen)})"
                                 " and a weight > 0")
    ps = _parameters(s.plant, params)
    sigma = _noise(log, chosen, noise)
    model = _Model(s, log, ps, chosen, sigma, weights)
    try:
        z0 = np.ones(len(ps))
        lo = np.array([p.low for p in ps]) / model.start
        hi = np.array([p.high for p in ps]) / model.start

        r0 = model.residuals(z0)
        if not np.all(np.isfinite(r0)):
            raise ParameterError(f"{log.source}: the scenario's model does not simulate the log "
                                 f"({model.failures[0] if model.failures else 'non-finite'})")

        cache: dict = {}

        def fun(z):
            r = model.residuals(z)
            cache["z"], cache["r"] = np.array(z), r
            return r

        def jac(z):
            r = cache["r"] if "z" in cache and np.array_equal(cache["z"], z) else None
            return model.jacobian(z, r)

        budget = max_evaluations
        opts = {"method": "trf", "ftol": 1e-12, "xtol": 1e-12, "gtol": 1e-12, "x_scale": "jac"}
        # continuation over the horizon: an oscillation's phase over a whole log has many
        # local minima in its frequency; over the first eighth it has one, and each longer
        # stage starts where the shorter one ended
        n_log = len(log)
        z_stage = z0
        for frac in HORIZONS[:-1]:
            n_stage = int(n_log * frac)
            if n_stage < MIN_STAGE_SAMPLES:
                continue
            model.set_horizon(n_stage)
            cache.clear()
            z_stage = least_squares(fun, z_stage, jac=jac, bounds=(lo, hi),
                                    max_nfev=max(1, budget // (4 * (len(ps) + 1))), **opts).x
        model.set_horizon(n_log)
        cache.clear()
        left = budget - model.n_simulations
        res = least_squares(fun, z_stage, jac=jac, bounds=(lo, hi),
                            max_nfev=max(1, left // (2 * (len(ps) + 1))), **opts)
        if noise is None or len(noise) < len(chosen):  # reweight by the fit's own residuals
            sim = model.simulate(res.x)
            for name in chosen:
                if noise and name in noise:
                    continue
                rms = float(np.sqrt(np.mean((sim[name] - log.signals[name]) ** 2)))
                sigma[name] = max(rms, _noise_floor(log.signals[name]))
            model.scale = np.array([weights.get(n, 1.0) / sigma[n] for n in chosen])
            cache.clear()
            left = budget - model.n_simulations
            if left > len(ps) + 1:
                res = least_squares(fun, res.x, jac=jac, bounds=(lo, hi),
                                    max_nfev=max(1, left // (len(ps) + 1)), **opts)
        z = res.x
        sim = model.simulate(z)  # the estimate's run: its residuals, fits and signals
        r = model.scaled(sim)
        J = model.jacobian(z, r)
        N, p = r.size, len(ps)
        keys = tuple(p_.key for p_ in ps)
        # at the estimate: a parameter the signals do not depend on is not in the log
        norms = np.linalg.norm(J, axis=0)
        keep = norms > MIN_SENSITIVITY * max(norms.max(), 1e-300)
        problems = [f"{k}: the log does not determine it (the signals {', '.join(chosen)} do not "
                    f"change with it: Jacobian column {n / max(norms.max(), 1e-300):.1e} of the "
                    "largest; e.g. the surface from a log without contact)"
                    for k, n, ok in zip(keys, norms, keep, strict=True) if not ok]
        dof = max(N - p, 1)
        s2 = float(r @ r) / dof
        inv = np.full((p, p), np.nan)  # (JᵀJ)⁻¹: its shape is the correlation, s² its size
        cond = float("inf")
        if keep.any():  # the others' uncertainty, the undetermined ones left out
            U, S, Vt = np.linalg.svd(J[:, keep], full_matrices=False)
            cond = float(S[0] / S[-1]) if S[-1] > 0 else float("inf")
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                inv[np.ix_(keep, keep)] = (Vt.T / S**2) @ Vt
        cov_z = inv * s2
        theta = z * model.start
        se = np.sqrt(np.clip(np.diag(cov_z), 0.0, None)) * model.start
        with np.errstate(divide="ignore", invalid="ignore"):
            corr = inv / np.sqrt(np.outer(np.diag(inv), np.diag(inv)))
        q = float(stdtrit(dof, 0.975))
        for i in range(p):
            for j in range(i + 1, p):
                if abs(corr[i, j]) > MAX_CORRELATION:
                    problems.append(f"{keys[i]} and {keys[j]}: correlation {corr[i, j]:+.4f} (the "
                                    "log determines a combination of them, not each; fix one)")
        if not cond < MAX_CONDITION:
            problems.append(f"the scaled Jacobian's condition number is {cond:.3g} (> "
                            f"{MAX_CONDITION:.0e}): the estimates are not determined by this log")
        at_bound = [k for k, v, a, b in zip(keys, z, lo, hi, strict=True)
                    if math.isclose(v, a, rel_tol=1e-9) or math.isclose(v, b, rel_tol=1e-9)]
        ident = Identification(
            keys=keys,
            estimates=dict(zip(keys, map(float, theta), strict=True)),
            stderr=dict(zip(keys, map(float, se), strict=True)),
            ci95={k: (float(v - q * e), float(v + q * e)) for k, v, e in zip(keys, theta, se,
                                                                             strict=True)},
            correlation=corr, fit_percent={n: fit_percent(log.signals[n], sim[n]) for n in chosen},
            noise=dict(sigma), cost=float(0.5 * r @ r), n_evaluations=model.n_simulations,
            converged=bool(res.success) and not at_bound,
            message=(res.message if not at_bound else
                     f"stopped at a bound of {', '.join(at_bound)} (widen it)"),
            condition_number=cond, problems=tuple(problems),
            scenario=apply_overrides(s, [f"{k}={float(v)!r}" for k, v in zip(keys, theta,
                                                                               strict=True)]),
            log=log, simulated=sim, starts={p_.key: p_.start for p_ in ps},
            elapsed_s=time.perf_counter() - t0)
        if problems and check:
            raise IdentifiabilityError(problems, ident)
        return ident
    finally:
        model.close()


def write_identification(ident: Identification, directory) -> list[Path]:
    """``identified.toml`` (loads with ``flexarm validate``), ``identify.json`` (the
    ``--json`` object), ``fit.csv`` (log and model per signal), ``residuals.png``."""
    import json

    import pandas as pd

    from ..io.scenario import scenario_to_toml  # deferred: numba
    from ..figures.runs import save_figures  # deferred: pydantic

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written = [write_text(out / "identified.toml", scenario_to_toml(ident.scenario)),
               write_text(out / "identify.json", json.dumps(ident.to_dict(), indent=2) + "\n")]
    frame = pd.DataFrame({"time [s]": ident.log.t})
    for name in ident.fit_percent:
        unit = MEASURED[name]
        frame[f"{name} [{unit}]"] = ident.log.signals[name]
        frame[f"{name}_model [{unit}]"] = ident.simulated[name]
    written.append(atomic_write(out / "fit.csv",
                                lambda tmp: frame.to_csv(tmp, index=False, float_format="%.17g")))
    return written + save_figures({"residuals": ident.figure()}, out)
