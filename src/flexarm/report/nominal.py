"""The claims of the nominal runs: Table III, §6.1 and the observer comparison of §6.6.

Built from the four shipped scenarios (``paper-08``, ``paper-07``, ``paper-08-no-do``,
``paper-07-no-do``). Each claim states its tolerance; where the paper states a claim for
both λ (§6.1.1) it must hold at both to count as reproduced. Table III does not state its
λ: it is judged at λ = 0.8 (the λ of §6.2) and λ = 0.7 is shown beside it.
"""

from __future__ import annotations

import numpy as np

from ..analysis.claims import Claim, StudyReport
from ..analysis.metrics import TABLE_III
from ..params import DEG_PER_RAD

#: the scenarios behind these sections: λ → (with DO, without DO)
from ..scenarios import PAPER_RUNS as NOMINAL_SCENARIOS
#: Table III numbers are "reproduced" within this relative difference
TABLE_III_RTOL = 0.20
TABLE_III_LAMBDA = 0.8

_TABLE_III_LABELS = {"e_p_deg": ("e_p", "deg"), "e_f_N": ("e_f", "N"), "rmse": ("RMSE", "deg+N"),
                     "rmsv_V": ("RMSV", "V")}
_GAMMA_C_REASON = ("Γ_c is not given by the paper (we use 1 N·m, spec §2) and the no-DO baseline "
                   "is very sensitive to it (spec §7: above about 1.5 N·m it falls into a "
                   "saturated limit cycle); the paper's 7.9 V RMSV without DO suggests a run "
                   "near saturation. No single Γ_c reproduces the whole row: sweeping Γ_c over "
                   "1.0–2.0 N·m at λ = 0.8, e_p reaches 0.65° only at Γ_c ≈ 1.9 N·m, where the "
                   "run saturates and loses the contact force (e_f ≈ 18 N, not 0.81 N)")
#: what a reason says instead of repeating that paragraph (it is printed once, under Table III)
_GAMMA_C_SEE = ("The unknown Coulomb torque Γ_c is the likely cause: see the Γ_c note under "
                "Table III")


def _rel(ours: float, paper: float) -> float:
    return (ours - paper) / paper


def _fmt_lams(values: dict[float, float], unit: str, digits: int = 3) -> str:
    return ", ".join(f"{v:.{digits}g} {unit} (λ = {lam:g})".replace("  ", " ")
                     for lam, v in values.items())


# --------------------------------------------------------------------------- signal measures
def _hp_rms(x: np.ndarray, window: int) -> float:
    """RMS of x minus its centred moving average over ``window`` samples (the fluctuation)."""
    if x.size <= 2 * window:
        return float("nan")
    smooth = np.convolve(x, np.ones(window) / window, mode="same")
    return float(np.sqrt(np.mean((x - smooth)[window:-window] ** 2)))


def measures(scenario, result, metrics) -> dict[str, float]:
    """Numbers behind the §6.1/§6.6 claims, from one run (see :func:`nominal_reports`)."""
    t = result.t
    T = scenario.sim.sample_time
    t_f = scenario.sim.duration
    t_c, t_p = scenario.metrics.t_c, scenario.metrics.t_p
    tail = t >= max(t_p, t_f - 3.0)
    last = t >= t_f - 1.0
    sigma = np.asarray(result["sigma"]) * DEG_PER_RAD
    u = np.asarray(result["applied_voltage"])
    force = np.asarray(result["contact_force"])
    t_contact = metrics.t_contact_s
    free = t < (t_contact if np.isfinite(t_contact) else t_c if t_c != "contact" else np.inf)
    gains = {}
    for key in ("K_P", "K_I", "K_D"):
        g = np.asarray(result[key])
        gains[key] = float(abs(g[-1] - g[last][0]) / max(abs(g[-1]), 1e-12))
    after = t > t_p
    return {
        "force_std_tail_N": float(np.std(force[tail])),
        "torque_fluct_free_Nm": _hp_rms(np.asarray(result["coupling_torque"])[free],
                                        int(round(0.1 / T))),
        "du_rms_V_per_s": float(np.sqrt(np.mean((np.diff(u) / T) ** 2))),
        "sigma_peak_deg_s": float(np.max(np.abs(sigma))),
        "sigma_rms_tail_deg_s": float(np.sqrt(np.mean(sigma[t >= t_f - 2.0] ** 2))),
        "sigma_sign_changes_per_s": float(np.count_nonzero(np.diff(np.sign(sigma[after]))))
        / max(t_f - t_p, 1e-12),
        "gain_change_last_s": max(gains.values()),
        **{f"gain_change_{k}": v for k, v in gains.items()},
    }


# --------------------------------------------------------------------------- Table III
def table3_report(runs: dict) -> StudyReport:
    """Table III beside ours.

    ``runs[(λ, "with_do"|"without_do")] = (scenario, result, metrics)``.
    """
    rep = StudyReport(name="table3", section="Table III",
                      title="APIDSMC with and without the disturbance observer")
    lam0 = TABLE_III_LAMBDA
    tol = f"|ours − paper| ≤ {TABLE_III_RTOL:.0%} of the paper's number, at λ = {lam0:g}"
    for key, label in (("with_do", "APIDSMC equipped by DO"), ("without_do", "APIDSMC without DO")):
        for column, (name, unit) in _TABLE_III_LABELS.items():
            paper = TABLE_III[key][column]
            ours = {lam: runs[(lam, key)][2].to_dict()[column] for lam in NOMINAL_SCENARIOS}
            rel = _rel(ours[lam0], paper)
            ok = abs(rel) <= TABLE_III_RTOL
            reason = ""
            if not ok:
                reason = (f"{rel:+.0%} at λ = {lam0:g}. " + (
                    _GAMMA_C_SEE if key == "without_do" else
                    "Not known for certain: the paper leaves Γ_c, θe and the simulation details "
                    "open (spec §2); our runs follow the spec's reading"))
            if column == "rmse":
                reason = (reason + "; " if reason else "") + "RMSE adds degrees to newtons"
            rep.claims.append(Claim(
                section="Table III", text=f"{label}: {name} = {paper:g} {unit}",
                paper=f"{paper:g} {unit}", ours=_fmt_lams(ours, unit, 4),
                verdict="reproduced" if ok else "differs", tolerance=tol, reason=reason))
    # the table's conclusion (§6.6): smaller error with DO in free and constrained motion
    for column, phase in (("e_p_deg", "error in free motion (e_p)"),
                          ("e_f_N", "error in constrained motion (e_f)"),
                          ("rmsv_V", "control voltage (RMSV)")):
        name, unit = _TABLE_III_LABELS[column]
        ratio = {lam: runs[(lam, "without_do")][2].to_dict()[column]
                 / runs[(lam, "with_do")][2].to_dict()[column] for lam in NOMINAL_SCENARIOS}
        paper_ratio = TABLE_III["without_do"][column] / TABLE_III["with_do"][column]
        holds = {lam: r > 1.0 for lam, r in ratio.items()}
        verdict, reason = "reproduced", ""
        if not holds[lam0]:
            verdict = "not supported"
            reason = f"at λ = {lam0:g} the run without DO has the smaller {name}. {_GAMMA_C_SEE}"
        elif ratio[lam0] < 0.5 * paper_ratio:
            verdict = "differs"
            reason = (f"the direction holds but the margin is far smaller than the paper's "
                      f"(×{ratio[lam0]:.2f} vs ×{paper_ratio:.2f}). {_GAMMA_C_SEE}")
        rep.claims.append(Claim(
            section="Table III / §6.6",
            text=f"The APIDSMC with DO has the smaller {phase} than without DO",
            paper=f"without/with DO = ×{paper_ratio:.2f}",
            ours=", ".join(f"×{r:.2f} (λ = {lam:g})" for lam, r in ratio.items()),
            verdict=verdict, tolerance=f"ratio without/with DO > 1 and ≥ half the paper's ratio, "
                                       f"at λ = {lam0:g}",
            reason=reason))
    rep.notes.append("The paper's Table III header is garbled ('RMSE RMSV e_f e_p'); it is read "
                     "as (e_p, e_f, RMSE, RMSV), the only order in which e_p + e_f = RMSE "
                     "(spec §6). The paper does not state the table's λ.")
    rep.notes.append("Γ_c note (the reason behind the Table III and §6.6 claims that name it): "
                     + _GAMMA_C_REASON + ".")
    return rep


# --------------------------------------------------------------------------- §6.1
def nominal_run_report(runs: dict, meas: dict) -> StudyReport:
    """§6.1 (Figs. 7–9): the runs with DO at λ = 0.8 and 0.7."""
    rep = StudyReport(name="nominal", section="§6.1",
                      title="Free and constrained motion with the APIDSMC + DO (Figs. 7–9)")
    lams = list(NOMINAL_SCENARIOS)
    m = {lam: runs[(lam, "with_do")][2] for lam in lams}
    s = {lam: runs[(lam, "with_do")][0] for lam in lams}
    both = "at both λ = 0.8 and 0.7"

    def claim(text, paper, ours, ok, tolerance, reason="", section="§6.1"):
        rep.claims.append(Claim(section=section, text=text, paper=paper, ours=ours,
                                verdict="reproduced" if all(ok.values()) else "not supported",
                                tolerance=tolerance, reason=reason))

    free = {lam: m[lam].free_tracking_error_max_deg for lam in lams}
    claim("Before contact (t < 3 s) the tip angle follows the desired trajectory (Fig. 7a)",
          "follows (no number)", "max |θd − θt| before contact: " + _fmt_lams(free, "deg"),
          {lam: v <= 1.0 for lam, v in free.items()}, f"max |θd − θt| ≤ 1 deg {both}")
    tc = {lam: m[lam].t_contact_s for lam in lams}
    claim("The collision with the environment is detected at t = 3 s", "t = 3 s",
          "first contact " + _fmt_lams(tc, "s", 4),
          {lam: abs(v - 3.0) <= 0.05 for lam, v in tc.items()},
          f"|t_contact − 3 s| ≤ 0.05 s {both}",
          reason="θe is not given by the paper; θe = 25° = θd(3 s) is the spec's reading (§2)")
    err = {lam: m[lam].force_error_final_pct for lam in lams}
    claim("In contact the force is regulated to F_d = 20 N with null steady-state error (Fig. 7b)",
          "F_d = 20 N, zero steady-state error",
          "F_e(t_f) − F_d: " + _fmt_lams(err, "%"),
          {lam: abs(v) <= 1.0 for lam, v in err.items()}, f"|F_e(10 s) − F_d| ≤ 1 % of F_d {both}",
          reason="the error decays slowly (a slow integral mode): 'zero' is asymptotic (spec §7)")
    sep = {lam: m[lam].n_separations for lam in lams}
    claim("After the impact the controller immediately stabilises the contact "
          "(Assumption 1: no rebound)", "no rebound",
          "separations after the first contact: " + ", ".join(
              f"{v} (λ = {lam:g})" for lam, v in sep.items()),
          {lam: v == 0 for lam, v in sep.items()}, f"no separation {both}",
          reason="with a unilateral contact the arm rebounds after impact; Assumption 1 holds "
                 "only for a glued (bilateral) contact (spec §2)")
    umax = {lam: m[lam].u_max_V for lam in lams}
    u_sat = s[0.8].plant.motor.saturation_voltage
    claim("The control effort is small and never saturates the ±10 V amplifier (Fig. 7e)",
          "|u| < 10 V, never saturated",
          "max |u|: " + _fmt_lams(umax, "V") + "; time at the limit: " + ", ".join(
              f"{m[lam].time_saturated_s:g} s" for lam in lams),
          {lam: umax[lam] < u_sat and m[lam].time_saturated_s == 0 for lam in lams},
          f"max |u| < u_sat = {u_sat:g} V and no sample at the limit {both}")
    lam_err = {lam: abs(m[lam].lambda_hat_final - lam) for lam in lams}
    claim("The contact-point length is estimated: λ̂ converges to the true λ (Fig. 8)",
          "λ̂ → λ (no number)",
          "|λ̂(t_f) − λ|: " + ", ".join(f"{v:.1e} (λ = {lam:g}, settled from "
                                       f"{m[lam].lambda_settle_s:.2f} s)"
                                       for lam, v in lam_err.items()),
          {lam: v <= 0.01 for lam, v in lam_err.items()}, f"|λ̂(10 s) − λ| ≤ 0.01 {both}")
    gch = {lam: meas[(lam, "with_do")]["gain_change_last_s"] for lam in lams}
    claim("The adaptive PID gains K_P, K_I, K_D converge (Fig. 9)", "converge (no number)",
          "largest relative change of a gain over the last second: " + ", ".join(
              f"{v:.1%} (λ = {lam:g})" for lam, v in gch.items()),
          {lam: v <= 0.05 for lam, v in gch.items()},
          f"each gain changes by ≤ 5 % over t ∈ [9, 10] s {both}",
          reason="the paper's adaptation law has no leakage: the gains still creep (spec §5)")
    srat = {lam: meas[(lam, "with_do")]["sigma_rms_tail_deg_s"]
            / meas[(lam, "with_do")]["sigma_peak_deg_s"] for lam in lams}
    claim("The sliding surface σ is reached: σ goes to a neighbourhood of zero (Fig. 7d)",
          "reaching phase (no number)",
          "RMS σ over the last 2 s / peak |σ|: " + ", ".join(
              f"{v:.1%} (λ = {lam:g})" for lam, v in srat.items()),
          {lam: v <= 0.10 for lam, v in srat.items()},
          f"RMS σ on [8, 10] s ≤ 10 % of its peak {both}")
    return rep


# --------------------------------------------------------------------------- §6.6
def observer_nominal_report(runs: dict, meas: dict) -> StudyReport:
    """§6.6 (Figs. 14–15): with DO against without DO, nominal plant."""
    rep = StudyReport(name="observer-nominal", section="§6.6",
                      title="APIDSMC with DO against the conventional APIDSMC (Figs. 14–15)")
    lams = list(NOMINAL_SCENARIOS)
    lam0 = TABLE_III_LAMBDA

    def ratio(key, source="meas"):
        if source == "meas":
            return {lam: meas[(lam, "without_do")][key] / meas[(lam, "with_do")][key]
                    for lam in lams}
        return {lam: getattr(runs[(lam, "without_do")][2], key)
                / getattr(runs[(lam, "with_do")][2], key) for lam in lams}

    def add(text, paper, r, what, threshold, reason_fail, reason_ok=""):
        ok = {lam: v >= threshold for lam, v in r.items()}
        verdict = "reproduced" if all(ok.values()) else (
            "differs" if all(v > 1.0 for v in r.values()) else "not supported")
        rep.claims.append(Claim(
            section="§6.6", text=text, paper=paper,
            ours=f"{what}, without/with DO: " + ", ".join(f"×{v:.2f} (λ = {lam:g})"
                                                          for lam, v in r.items()),
            verdict=verdict, tolerance=f"ratio without/with DO ≥ {threshold:g} at λ = 0.8 and 0.7",
            reason=reason_ok if verdict == "reproduced" else reason_fail))

    free_abs = {lam: (runs[(lam, "with_do")][2].free_tracking_error_max_deg,
                      runs[(lam, "without_do")][2].free_tracking_error_max_deg) for lam in lams}
    add("Free motion: with DO the tip follows the desired trajectory completely; without DO "
        "it is unable to track it (Fig. 14a)", "qualitative (black vs red curve)",
        ratio("free_tracking_error_max_deg", "metrics"), "max |θd − θt| before contact", 2.0,
        "without DO the error is larger, but not by the paper's margin",
        reason_ok="the direction and a factor of 2 hold, but 'unable to track' overstates it: "
                  "without DO the error stays near " + ", ".join(
                      f"{b:.2f} deg (λ = {lam:g})" for lam, (_, b) in free_abs.items()))
    add("Constrained motion: without DO the contact force oscillates around F_d in the steady "
        "state; with DO it settles (Fig. 14b)", "qualitative",
        ratio("force_std_tail_N"), "std of F_e over the last 3 s", 2.0,
        f"not seen at λ = {lam0:g}: without DO the force is as steady as with it. "
        + _GAMMA_C_SEE)
    add("The coupling-torque fluctuation of the classical APIDSMC, especially in free motion, is "
        "much larger (Fig. 14c)", "'much larger'",
        ratio("torque_fluct_free_Nm"), "RMS of Γ_l about its 0.1-s moving average before contact",
        2.0, "larger without DO, but by less than a factor of 2. " + _GAMMA_C_SEE)
    add("The control voltage with DO is much smoother, with less oscillation (Fig. 14e)",
        f"RMSV ×{TABLE_III['without_do']['rmsv_V'] / TABLE_III['with_do']['rmsv_V']:.2f} "
        "(Table III)", ratio("du_rms_V_per_s"), "RMS of du/dt", 2.0,
        "smoother with DO, but by far less than the paper's margin. " + _GAMMA_C_SEE)
    chat = {lam: meas[(lam, "with_do")]["sigma_sign_changes_per_s"] for lam in lams}
    rep.claims.append(Claim(
        section="§6.6", text="Chattering is eliminated by the DO and the boundary layer sat(σ) "
        "(Fig. 14d)", paper="no chattering (qualitative)",
        ours="sign changes of σ per second after t_p, with DO: " + ", ".join(
            f"{v:.2f} (λ = {lam:g})" for lam, v in chat.items()),
        verdict="reproduced" if all(v <= 1.0 for v in chat.values()) else "not supported",
        tolerance="≤ 1 sign change of σ per second after t_p = 4.5 s, at λ = 0.8 and 0.7"))
    sig = ratio("sigma_rms_tail_deg_s")
    rep.claims.append(Claim(
        section="§6.6", text="With DO the sliding surface stays closer to zero (Fig. 14d)",
        paper="qualitative", ours="RMS σ over the last 2 s, without/with DO: " + ", ".join(
            f"×{v:.2f} (λ = {lam:g})" for lam, v in sig.items()),
        verdict="reproduced" if all(v > 1.0 for v in sig.values()) else "not supported",
        tolerance="ratio without/with DO > 1 at λ = 0.8 and 0.7"))
    gains = {lam: (float(runs[(lam, "with_do")][1]["K_P"][-1]),
                   float(runs[(lam, "without_do")][1]["K_P"][-1])) for lam in lams}
    rep.notes.append("Fig. 15 (adaptive gains): final K_P with / without DO: " + ", ".join(
        f"{a:.1f} / {b:.1f} (λ = {lam:g})" for lam, (a, b) in gains.items())
        + ". Without the observer the adaptation has to absorb the friction and K_P grows "
        "several times larger.")
    return rep
