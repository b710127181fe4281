"""The paper's performance criteria (eqs. 54–55) and a few more, from one closed-loop run.

Definitions (spec §6; T the sample time, sums over the logged samples t_k = k·T):

* e_p = √(Σ_{0 ≤ t_k ≤ t_c} (θd − θt)² · T/t_f)   free-motion tracking error, eq. (54) [deg]
* e_f = √(Σ_{t_p ≤ t_k ≤ t_f} (F_d − F_e)² · T/t_f) force-regulation error, eq. (54) [N]
* RMSE = e_p + e_f                                 eq. (54); adds degrees to newtons
* RMSV = √(Σ_{0 ≤ t_k ≤ t_f} u² · T/t_f)            control voltage, eq. (55) [V]

Decisions where the paper is silent (all named here, tested in tests/analysis):

* Both windows are **inclusive** at both ends, as the sums of eq. (54) are written
  (``t=0`` to ``t_c``): with T = 1 ms, t_c = 3 s the position sum has 3001 terms.
  Sample times are compared with a tolerance of 10⁻⁶·T, so t_k = 3000·T counts as t_c.
* ``t_c = "contact"`` (``metrics.t_c`` in a scenario): the position window ends at the
  first contact event instead (the whole run when there is none), and the force window
  starts at t_p or at that contact, whichever is later (at t_p when there is none).
* Every sum is normalised by t_f (not by the window length), as printed.
* θd is the controller's logged internal ``theta_d`` when present, otherwise the
  controller's ``trajectory`` evaluated at t_k. θt is the **true** tip angle of the
  plant (signal ``tip_angle``), not the fictitious arm's. Angles are converted to
  degrees (the paper's unit) before squaring.
* F_e is the **true** contact force on the environment (signal ``contact_force``),
  zero while free; F_d defaults to the controller's ``desired_force``.
* u is the **applied** (saturated) voltage, the one that reaches the motor.
* t_f defaults to ``result.settings.duration`` (the intended run length). A run that
  diverged early has fewer samples; its sums are still divided by t_f and its
  ``status`` says so — compare such numbers with care.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..control.trajectory import evaluate
from ..errors import ParameterError
from ..sim import _online_metrics as om
from ..sim._online_metrics import LAMBDA_SETTLE_TOL  # noqa: F401  (|λ̂ − λ| ≤ it: settled)
from ..sim.records import MetricTrace

#: Table III of the paper, read as (e_p [deg], e_f [N], RMSE, RMSV [V]) as spec §6 says
#: (the printed header "RMSE RMSV e_f e_p" is garbled: e_p + e_f = RMSE only in this order).
#: The paper does not state λ for this table.
TABLE_III = {
    "with_do": {"e_p_deg": 0.3132, "e_f_N": 0.2422, "rmse": 0.554, "rmsv_V": 1.8618},
    "without_do": {"e_p_deg": 0.6520, "e_f_N": 0.8060, "rmse": 1.4580, "rmsv_V": 7.9284},
}



@dataclass(frozen=True)
class PaperMetrics:
    """Metrics of one run; see the module docstring for the exact definitions.

    Attributes
    ----------
    e_p_deg : free-motion tracking error e_p of eq. (54) [deg]
    e_f_N : force-regulation error e_f of eq. (54) [N]
    rmse : e_p + e_f of eq. (54); **mixes units** (deg + N), so read the two parts too
    rmsv_V : RMSV of eq. (55), of the applied voltage [V]
    u_max_V : max |applied voltage| over the run [V]
    time_saturated_s : time during which the command was at or beyond ±u_sat, i.e. the
        number of samples t_k < t_f with |u_k| ≥ u_sat times T (each held for one T) [s]
    t_contact_s : time of the first contact event [s] (NaN if never in contact)
    n_separations : number of separation events (unilateral contact lost)
    force_final_N : true contact force at the last sample [N]
    force_error_final_pct : 100·(F_e(t_end) − F_d)/F_d, signed [%]
    lambda_hat_final : estimated contact ratio λ̂ at the last sample (NaN if not logged)
    lambda_settle_s : first time after which |λ̂ − λ| ≤ 0.01 holds up to the end of the
        run, λ the plant's true contact ratio [s] (NaN if it does not hold at the end)
    force_error_last_max_N : max |F_e − F_d| over the run's last second (t ≥ t_f − 1 s;
        NaN when the run ended before it) [N]
    free_tracking_error_max_deg : max |θd − θt| before the first contact (whole run if
        there is none) [deg]
    status : the run's status ("completed", "diverged", "failed")
    """

    e_p_deg: float
    e_f_N: float
    rmse: float
    rmsv_V: float
    u_max_V: float
    time_saturated_s: float
    t_contact_s: float
    n_separations: int
    force_final_N: float
    force_error_final_pct: float
    lambda_hat_final: float
    lambda_settle_s: float
    free_tracking_error_max_deg: float
    force_error_last_max_N: float
    status: str

    def to_dict(self) -> dict:
        """JSON-friendly dict of exactly the fields above (NaN and ±inf become None)."""
        out = {}
        for key, value in asdict(self).items():
            if isinstance(value, (float, np.floating)):
                value = float(value)
                out[key] = value if math.isfinite(value) else None
            elif isinstance(value, (int, np.integer)) and not isinstance(value, bool):
                out[key] = int(value)
            else:
                out[key] = value
        return out


def _desired_angle(result) -> np.ndarray:
    try:
        return np.asarray(result["theta_d"], dtype=float)
    except KeyError:
        pass
    spec = getattr(result.controller, "trajectory", None)
    if spec is None:
        raise ParameterError(
            "paper_metrics: the result has no internal 'theta_d' and its controller "
            f"({type(result.controller).__name__}) has no 'trajectory' to evaluate θd from"
        )

    return evaluate(spec, result.t)[0]


def paper_metrics(result, *, t_c: float | str = 3.0, t_p: float = 4.5, t_f: float | None = None,
                  desired_force: float | None = None) -> PaperMetrics:
    """Eqs. (54)–(55) and companion numbers of one :class:`~flexarm.sim.result.SimulationResult`.

    Parameters
    ----------
    result : SimulationResult
        A closed-loop run (any status).
    t_c : float or "contact"
        End of the position window of e_p (the paper's collision time) [s]; ``"contact"``:
        the first contact event (see the module docstring).
    t_p : float
        Start of the force window of e_f, t_p ∈ (t_c, t_f) [s].
    t_f : float, optional
        End of the run and normaliser of every sum (default ``result.settings.duration``,
        or the last logged time if the result has no settings) [s].
    desired_force : float, optional
        F_d [N] (default the controller's ``desired_force``).
    """
    t = np.asarray(result.t, dtype=float)
    if t.size == 0:
        raise ParameterError("paper_metrics: the result has no samples")
    settings = getattr(result, "settings", None)
    T = float(settings.sample_time) if settings is not None else (
        float(t[1] - t[0]) if t.size > 1 else float("nan"))
    if t_f is None:
        t_f = float(settings.duration) if settings is not None else float(t[-1])

    follow = t_c == om.T_C_CONTACT
    for name, value in ((("t_p", t_p), ("t_f", t_f)) if follow
                        else (("t_c", t_c), ("t_p", t_p), ("t_f", t_f))):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ParameterError(f"paper_metrics: {name} = {value!r} must be a finite number ≥ 0")
    if not t_f > 0:
        raise ParameterError(f"paper_metrics: t_f = {t_f!r} must be > 0")
    if not (t_p <= t_f if follow else t_c <= t_p <= t_f):
        raise ParameterError(f"paper_metrics: need t_c ≤ t_p ≤ t_f, got t_c = {t_c!r}, "
                             f"t_p = {t_p!r}, t_f = {t_f!r}")
    if desired_force is None:
        desired_force = getattr(result.controller, "desired_force", None)
        if desired_force is None:
            raise ParameterError("paper_metrics: desired_force not given and the controller "
                                 f"({type(result.controller).__name__}) has none")
    F_d = float(desired_force)

    from ..sim.engine import event_arrays  # deferred: numba

    if not math.isfinite(T):
        raise ParameterError("paper_metrics: the sample time is unknown (one sample, no "
                             "settings)")
    theta_d = _desired_angle(result)
    plant = getattr(result, "plant", None)
    u = np.asarray(result["applied_voltage"], dtype=float)
    mc = np.zeros(om.NMC)
    mc[om.M_TC], mc[om.M_TP], mc[om.M_TF], mc[om.M_FD] = om.t_c_slot(t_c), t_p, t_f, F_d
    mc[om.M_TLAST] = t_f - om.FORCE_WINDOW_S
    mc[om.M_LAM] = plant.environment.contact_ratio if plant is not None else float("nan")
    mc[om.M_USAT] = (plant.motor.saturation_voltage if plant is not None
                     else float(np.max(np.abs(u))))
    try:
        lam_hat = np.asarray(result["lambda_hat"], dtype=float)
    except KeyError:
        lam_hat = np.full(t.size, np.nan)
    if getattr(settings, "log_every", 1) > 1:  # decimated: the kernel's sums, every sample
        return _from_kernel(result, mc, T)
    ev_t, ev_code = event_arrays(result.events)
    ma = np.zeros(om.NMA)
    trace = MetricTrace(t, theta_d, np.asarray(result["tip_angle"], dtype=float),
                        np.asarray(result["contact_force"], dtype=float),
                        np.asarray(result["command_voltage"], dtype=float), u, lam_hat)
    om.metrics_from_trace(ma, mc, T, trace, ev_t, ev_code)
    return PaperMetrics(**om.metrics_from_accumulator(ma, mc, T), status=str(result.status))


def _from_kernel(result, mc: np.ndarray, T: float) -> PaperMetrics:
    """The metrics of a run whose trace keeps every k-th sample (``sim.log_every`` = k > 1):
    the kernel accumulated them over every sample, with its windows; other windows would
    need the samples the trace dropped, so they are refused."""
    ma = getattr(result, "kernel_metrics", None)
    used = getattr(result, "kernel_metric_config", None)
    slots = [om.M_TC, om.M_TP, om.M_TF, om.M_FD, om.M_TLAST]
    if ma is None or used is None or not np.array_equal(
            np.asarray(used)[slots], mc[slots], equal_nan=True):
        def text(v):
            return "contact" if v is not None and math.isnan(v[om.M_TC]) else (
                "?" if v is None else f"{v[om.M_TC]:g}")
        raise ParameterError(
            f"paper_metrics: the trace keeps every {result.log_every}-th sample "
            f"(sim.log_every = {result.log_every}), so its metrics are the kernel's, "
            f"accumulated with t_c = {text(used)}, t_p, t_f, F_d of the run; these windows "
            f"(t_c = {text(mc)}) need sim.log_every = 1")
    return PaperMetrics(**om.metrics_from_accumulator(np.asarray(ma), np.asarray(used), T),
                        status=str(result.status))


def scenario_metrics(s, result) -> PaperMetrics:
    """:func:`paper_metrics` of a run of scenario ``s``, with the scenario's windows."""
    return paper_metrics(result, t_c=s.metrics.t_c, t_p=s.metrics.t_p, t_f=s.sim.duration)
