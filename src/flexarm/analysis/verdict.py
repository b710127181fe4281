"""Task verdicts beside the numerical status: did the run do what the controller is for?

``status = "completed"`` says only that the integration reached t_f. A run can complete and
still fail the task; each verdict below is one way to fail it, with its tolerance stated:

================== ======================================================================
verdict (field)    passes when
================== ======================================================================
contact_made       the arm touched the surface (a contact event; its time is reported)
force_regulated    |F_e − F_d| ≤ max(10 % of |F_d|, 0.1 N) at every sample of the last
                   second of the run (``flexarm.sim._online_metrics.FORCE_WINDOW_S``,
                   accumulated in the kernel: single runs and study rows alike); a run
                   that did not complete is judged on F_e at its end
                   (``force_basis = "final sample"``)
not_saturated      the command was at ±u_sat for at most 10 % of the run
lambda_off_bounds  the estimate λ̂(t_f) is not at a bound of its projection
                   [contact_ratio_min, contact_ratio_max] (pinned: the estimator gave up)
tracking_ok        max |θd − θt| before contact ≤ 2° (the whole run when there is no contact)
================== ======================================================================

The task is done (``passed``) when the run completed and every verdict passes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field


__all__ = ["FORCE_REL_TOL", "VERDICT_COLUMNS", "Verdict", "run_verdict",
           "summary_fractions", "verdict_from_metrics", "verdict_passes"]

FORCE_REL_TOL = 0.10          # |F_e − F_d| ≤ 10 % of F_d …
FORCE_ABS_TOL = 0.1           # … and never tighter than 0.1 N [N]
SATURATED_FRACTION = 0.10     # at ±u_sat for more than 10 % of the run fails
TRACKING_TOL_DEG = 2.0        # max |θd − θt| before contact [deg]
_BOUND_TOL = 1e-9             # λ̂ within this of a bound counts as pinned

#: the study table's verdict columns (True: passed), in this order
VERDICT_COLUMNS = ("verdict_passed", "verdict_contact_made", "verdict_force_regulated",
                   "verdict_not_saturated", "verdict_lambda_off_bounds", "verdict_tracking_ok")


def _finite(x) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class Verdict:
    """Task verdicts of one run (see the module docstring for the tolerances)."""

    status: str
    contact_made: bool
    contact_time_s: float | None
    force_regulated: bool
    force_error_max_N: float | None
    force_tolerance_N: float
    force_basis: str                 # "last second" or "final sample"
    not_saturated: bool
    time_saturated_s: float | None
    saturation_limit_s: float
    lambda_off_bounds: bool | None   # None: the controller estimates no λ (does not apply)
    lambda_hat_final: float | None
    lambda_bounds: tuple[float, float]
    tracking_ok: bool
    tracking_error_max_deg: float | None
    tracking_tolerance_deg: float
    failures: tuple[str, ...] = field(default=())

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_dict(self) -> dict:
        d = asdict(self)
        d["lambda_bounds"] = list(self.lambda_bounds)
        d["failures"] = list(self.failures)
        d["passed"] = self.passed
        return d

    def columns(self) -> dict[str, bool]:
        """The study table's verdict columns."""
        # a study's columns are booleans: a verdict that does not apply does not fail
        return dict(zip(VERDICT_COLUMNS, (self.passed, self.contact_made, self.force_regulated,
                                          self.not_saturated, self.lambda_off_bounds is not False,
                                          self.tracking_ok), strict=True))

    def line(self) -> str:
        """One line for a terminal: ``task: done`` or ``task: FAILED (…)``."""
        if self.passed:
            t = self.contact_time_s
            return (f"task: done (contact at {t:.3f} s, |F_e − F_d| ≤ "
                    f"{self.force_error_max_N:.3g} N over the {self.force_basis}, "
                    f"tolerance {self.force_tolerance_N:.3g} N)")
        return "task: FAILED (" + "; ".join(self.failures) + ")"


def _judge(*, status, t_contact, force_err, force_tol, basis, t_sat, sat_limit, lam, bounds,
           track, track_tol, desired_force) -> Verdict:
    failures = []
    if status != "completed":
        failures.append(f"status {status}")
    contact = t_contact is not None
    if not contact:
        failures.append("never touched the surface")
    force = force_err is not None and force_err <= force_tol
    if not force:
        what = "no force" if force_err is None else f"|F_e − F_d| up to {force_err:.3g} N"
        failures.append(f"force not regulated: {what} over the {basis} (F_d = "
                        f"{desired_force:g} N, tolerance {force_tol:.3g} N)")
    saturation = t_sat is not None and t_sat <= sat_limit
    if not saturation:
        failures.append(f"saturated {t_sat if t_sat is not None else float('nan'):.3f} s "
                        f"(limit {sat_limit:.3g} s)")
    # a controller without a contact-ratio estimator (no bounds): the verdict does not apply
    lo, hi = bounds if bounds is not None else (float("nan"), float("nan"))
    pinned = bounds is not None and (lam is None or min(abs(lam - lo), abs(lam - hi))
                                     <= _BOUND_TOL)
    if pinned:
        failures.append("λ̂ not estimated" if lam is None else
                        f"λ̂ pinned at its bound {lo if abs(lam - lo) <= abs(lam - hi) else hi:g}")
    tracking = track is not None and track <= track_tol
    if not tracking:
        failures.append("tracking error before contact not available" if track is None else
                        f"tracking error before contact {track:.3g} deg > {track_tol:g} deg")
    return Verdict(status=status, contact_made=contact, contact_time_s=t_contact,
                   force_regulated=force, force_error_max_N=force_err, force_tolerance_N=force_tol,
                   force_basis=basis, not_saturated=saturation, time_saturated_s=t_sat,
                   saturation_limit_s=sat_limit,
                   lambda_off_bounds=None if bounds is None else not pinned,
                   lambda_hat_final=lam, lambda_bounds=(lo, hi),
                   tracking_ok=tracking, tracking_error_max_deg=track,
                   tracking_tolerance_deg=track_tol, failures=tuple(failures))


def _force_tol(desired_force: float) -> float:
    return max(FORCE_REL_TOL * abs(desired_force), FORCE_ABS_TOL)


def verdict_from_metrics(metrics: dict, scenario, *, force_error_max: float | None = None,
                         basis: str = "final sample") -> Verdict:
    """Verdicts from a metrics dict (:class:`~flexarm.analysis.metrics.PaperMetrics` fields).

    Without ``force_error_max`` the force is judged over the last second from the metrics'
    ``force_error_last_max_N`` (studies and single runs alike), or at t_f only,
    ``|F_e(t_f) − F_d|``, when the run did not complete.
    """
    c = scenario.controller
    F_d = float(c.desired_force)
    if force_error_max is None and str(metrics.get("status")) == "completed":
        force_error_max = _finite(metrics.get("force_error_last_max_N"))
        basis = "last second"
    if force_error_max is None:
        ff = _finite(metrics.get("force_final_N"))
        force_error_max = None if ff is None else abs(ff - F_d)
    t_f = float(scenario.sim.duration)
    return _judge(status=str(metrics.get("status")), t_contact=_finite(metrics.get("t_contact_s")),
                  force_err=_finite(force_error_max), force_tol=_force_tol(F_d), basis=basis,
                  t_sat=_finite(metrics.get("time_saturated_s")),
                  sat_limit=SATURATED_FRACTION * t_f,
                  lam=_finite(metrics.get("lambda_hat_final")),
                  bounds=_lambda_bounds(c),
                  track=_finite(metrics.get("free_tracking_error_max_deg")),
                  track_tol=TRACKING_TOL_DEG, desired_force=F_d)


def verdict_passes(metrics: dict, status, scenario):
    """Which rows :func:`verdict_from_metrics` passes (``passed``, every verdict), for
    arrays of metrics and statuses of runs of one scenario's controller and duration
    (a study's chunk): the same tests, with the same numbers, on whole columns. A row
    it passes has every study column True and no failure text; the others are judged
    row by row (:func:`verdict_from_metrics`, for the text of their failures)."""
    import numpy as np

    def column(name):
        return np.asarray(metrics[name], dtype=float)

    c = scenario.controller
    F_d = float(c.desired_force)
    completed = np.asarray(status).astype(str) == "completed"
    with np.errstate(invalid="ignore", over="ignore"):
        # completed: the last second's error; else |F_e(t_f) − F_d| (NaN when unknown)
        err = np.where(completed, column("force_error_last_max_N"), np.nan)
        err = np.where(np.isfinite(err), err, np.abs(column("force_final_N") - F_d))
        ok = (completed & np.isfinite(column("t_contact_s"))
              & (np.where(np.isfinite(err), err, np.inf) <= _force_tol(F_d)))
        t_sat = column("time_saturated_s")
        ok &= np.isfinite(t_sat) & (t_sat <= SATURATED_FRACTION * float(scenario.sim.duration))
        bounds = _lambda_bounds(c)
        if bounds is not None:
            lam, (lo, hi) = column("lambda_hat_final"), bounds
            ok &= np.isfinite(lam) & ~(np.minimum(np.abs(lam - lo), np.abs(lam - hi))
                                       <= _BOUND_TOL)
        track = column("free_tracking_error_max_deg")
        ok &= np.isfinite(track) & (track <= TRACKING_TOL_DEG)
    return ok


def _lambda_bounds(controller) -> tuple[float, float] | None:
    """The projection bounds of λ̂ of a controller that estimates λ (it logs ``lambda_hat``
    and has bounds), else None: the λ̂ verdict does not apply to it."""
    if "lambda_hat" not in tuple(getattr(controller, "internal_names", ()) or ()) \
            or not hasattr(controller, "contact_ratio_min"):
        return None
    return float(controller.contact_ratio_min), float(controller.contact_ratio_max)


def run_verdict(scenario, result, metrics=None) -> Verdict:
    """Verdicts of one run: the force over the last second of the run, from the metrics'
    ``force_error_last_max_N`` (the kernel's accumulator, the same one studies read)."""
    if metrics is None:
        from .metrics import scenario_metrics  # deferred: numba

        metrics = scenario_metrics(scenario, result)
    m = metrics.to_dict() if hasattr(metrics, "to_dict") else dict(metrics)
    return verdict_from_metrics(m, scenario)


def summary_fractions(table) -> dict[str, float]:
    """Fraction of the runs of a study table that pass each verdict (all runs counted)."""
    n = len(table)
    out = {}
    for col in VERDICT_COLUMNS:
        if col in table.columns:
            out[col.removeprefix("verdict_")] = float(table[col].astype(bool).sum()) / n if n \
                else 0.0
    return out
