"""paper_metrics against hand-computed values on synthetic results (eqs. 54–55)."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from flexarm.analysis.metrics import TABLE_III, PaperMetrics, paper_metrics
from flexarm.control.trajectory import PaperTrajectory
from flexarm.errors import ParameterError
from flexarm.params import SimSettings, plant_preset
from flexarm.sim._kernel import SIGNALS
from flexarm.sim.result import Event, SimulationResult

T = 0.1
T_F = 10.0
D2R = math.pi / 180.0
KEYS = {
    "e_p_deg", "e_f_N", "rmse", "rmsv_V", "u_max_V", "time_saturated_s", "t_contact_s",
    "n_separations", "force_final_N", "force_error_final_pct", "lambda_hat_final",
    "lambda_settle_s", "free_tracking_error_max_deg", "force_error_last_max_N", "status",
}


def synthetic(*, track_deg=0.0, force=20.0, u=0.0, u_cmd=None, lam=0.8, events=(),
              status="completed", theta_d=True, n=None, desired_force=20.0, contact_ratio=0.8):
    """A result at T = 0.1 s over 10 s (101 samples) with the given signal values.

    ``track_deg`` is θd − θt in degrees (θt = 0, θd = track); scalars or arrays.
    """
    t = np.arange(101 if n is None else n) * T
    ones = np.ones_like(t)
    track = np.asarray(track_deg, dtype=float) * ones
    sig = {name: np.zeros_like(t) for name, _, _ in SIGNALS}
    sig["time"] = t
    sig["tip_angle"] = np.zeros_like(t)
    sig["contact_force"] = np.asarray(force, dtype=float) * ones
    sig["applied_voltage"] = np.asarray(u, dtype=float) * ones
    sig["command_voltage"] = (np.asarray(u if u_cmd is None else u_cmd, dtype=float) * ones)
    internals = {"lambda_hat": np.asarray(lam, dtype=float) * ones}
    if theta_d:
        internals["theta_d"] = track * D2R
    controller = SimpleNamespace(desired_force=desired_force, trajectory=PaperTrajectory())
    return SimulationResult(
        signals=sig, internals=internals, events=tuple(Event(*e) for e in events),
        status=status, message="synthetic",
        plant=plant_preset("paper", contact_ratio=contact_ratio),
        settings=SimSettings(sample_time=T, duration=T_F), controller=controller,
        method="synthetic", substeps=1, final_state=np.zeros(5))


def test_constant_errors_give_known_rms_with_inclusive_windows():
    # 1 deg on 0 ≤ t ≤ 3: 31 samples; 2 N on 4.5 ≤ t ≤ 10: 56 samples; 3 V on all 101
    m = paper_metrics(synthetic(track_deg=1.0, force=18.0, u=3.0))
    assert m.e_p_deg == pytest.approx(math.sqrt(31 * 1.0 * T / T_F), rel=1e-12)
    assert m.e_f_N == pytest.approx(math.sqrt(56 * 4.0 * T / T_F), rel=1e-12)
    assert m.rmse == pytest.approx(m.e_p_deg + m.e_f_N, rel=1e-15)
    assert m.rmsv_V == pytest.approx(math.sqrt(101 * 9.0 * T / T_F), rel=1e-12)
    assert m.u_max_V == 3.0
    assert m.force_final_N == 18.0
    assert m.force_error_final_pct == pytest.approx(-10.0)
    assert m.status == "completed"


def test_window_edges_are_inclusive():
    t = np.arange(101) * T
    at_tc = np.where(np.isclose(t, 3.0), 1.0, 0.0)  # nonzero only at t = t_c exactly
    after_tc = np.where(np.isclose(t, 3.1), 1.0, 0.0)
    assert paper_metrics(synthetic(track_deg=at_tc)).e_p_deg == pytest.approx(math.sqrt(T / T_F))
    assert paper_metrics(synthetic(track_deg=after_tc)).e_p_deg == 0.0
    at_tp = np.where(np.isclose(t, 4.5), 17.0, 20.0)  # 3 N only at t = t_p
    before_tp = np.where(np.isclose(t, 4.4), 17.0, 20.0)
    assert paper_metrics(synthetic(force=at_tp)).e_f_N == pytest.approx(math.sqrt(9 * T / T_F))
    assert paper_metrics(synthetic(force=before_tp)).e_f_N == 0.0
    at_tf = np.where(np.isclose(t, 10.0), 17.0, 20.0)  # the last sample t = t_f counts
    assert paper_metrics(synthetic(force=at_tf)).e_f_N == pytest.approx(math.sqrt(9 * T / T_F))


def test_custom_windows_and_desired_force():
    m = paper_metrics(synthetic(track_deg=2.0, force=20.0), t_c=1.0, t_p=9.0, desired_force=21.0)
    assert m.e_p_deg == pytest.approx(math.sqrt(11 * 4.0 * T / T_F))
    assert m.e_f_N == pytest.approx(math.sqrt(11 * 1.0 * T / T_F))
    # t_f as normaliser and end of the windows
    m = paper_metrics(synthetic(u=2.0), t_f=5.0)
    assert m.rmsv_V == pytest.approx(math.sqrt(51 * 4.0 * T / 5.0))


def test_desired_angle_from_trajectory_when_not_logged():
    # θt = 0 and no theta_d internal: θd is eq. (56), computed here by hand in degrees
    m = paper_metrics(synthetic(theta_d=False))
    t = np.arange(31) * T
    thd = np.where(t < 1, 5 * t**2, np.where(t < 3, 10 * t - 5, 10 * (4 * t - t**2 / 2) - 50))
    assert m.e_p_deg == pytest.approx(math.sqrt(np.sum(thd**2) * T / T_F), rel=1e-9)


def test_saturation_time_and_peak_voltage():
    t = np.arange(101) * T
    u_cmd = np.where((t >= 1.0 - 1e-9) & (t < 2.0 - 1e-9), 12.0, 1.0)  # 10 samples over ±10 V
    m = paper_metrics(synthetic(u=np.clip(u_cmd, -10, 10), u_cmd=u_cmd))
    assert m.time_saturated_s == pytest.approx(1.0)
    assert m.u_max_V == 10.0
    # a command at the limit from the last sample on is held for no time
    last = np.where(np.isclose(t, 10.0), -10.0, 0.0)
    assert paper_metrics(synthetic(u=last)).time_saturated_s == 0.0


def test_contact_events_and_free_tracking_error():
    t = np.arange(101) * T
    track = np.where(t < 3.05, t / 10.0, 5.0)  # grows to 0.3 deg before contact, 5 after
    events = [(0.0, "breakaway"), (3.05, "contact"), (3.2, "separation"), (3.3, "contact"),
              (3.5, "separation"), (3.6, "contact")]
    m = paper_metrics(synthetic(track_deg=track, events=events))
    assert m.t_contact_s == 3.05
    assert m.n_separations == 2
    assert m.free_tracking_error_max_deg == pytest.approx(0.3)
    # no contact at all: the whole run is free motion
    m = paper_metrics(synthetic(track_deg=track))
    assert math.isnan(m.t_contact_s)
    assert m.free_tracking_error_max_deg == pytest.approx(5.0)
    assert m.to_dict()["t_contact_s"] is None


def test_lambda_settle_time():
    t = np.arange(101) * T
    lam = np.where(t < 4.0 - 1e-9, 0.5, 0.795)
    assert paper_metrics(synthetic(lam=lam)).lambda_settle_s == pytest.approx(4.0)
    blip = np.where(np.isclose(t, 6.0), 0.7, lam)  # leaves the band once, at t = 6 s
    m = paper_metrics(synthetic(lam=blip))
    assert m.lambda_settle_s == pytest.approx(6.1)
    assert m.lambda_hat_final == 0.795
    inside = np.where(t < 4.0 - 1e-9, 0.5, 0.8099)  # the band is |λ̂ − λ| ≤ 0.01
    assert paper_metrics(synthetic(lam=inside)).lambda_settle_s == pytest.approx(4.0)
    outside = np.where(t < 4.0 - 1e-9, 0.5, 0.8101)
    assert math.isnan(paper_metrics(synthetic(lam=outside)).lambda_settle_s)
    never = np.where(np.isclose(t, 10.0), 0.7, lam)
    m = paper_metrics(synthetic(lam=never))
    assert math.isnan(m.lambda_settle_s)
    assert m.to_dict()["lambda_settle_s"] is None
    assert paper_metrics(synthetic(lam=0.8)).lambda_settle_s == 0.0


def test_to_dict_has_exactly_the_keys_and_is_json():
    m = paper_metrics(synthetic(track_deg=1.0, status="diverged", n=40))
    d = m.to_dict()
    assert set(d) == KEYS
    assert isinstance(d["n_separations"], int)
    assert d["status"] == "diverged"
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    # a short (diverged) log is still normalised by the intended t_f
    assert d["e_p_deg"] == pytest.approx(math.sqrt(31 * T / T_F))
    assert set(PaperMetrics.__dataclass_fields__) == KEYS


def test_bad_windows_are_rejected():
    r = synthetic()
    with pytest.raises(ParameterError, match="t_c ≤ t_p ≤ t_f"):
        paper_metrics(r, t_c=5.0, t_p=4.0)
    with pytest.raises(ParameterError, match="t_c = nan"):
        paper_metrics(r, t_c=float("nan"))


def test_table_iii_is_read_as_ep_ef_rmse_rmsv():
    for row in TABLE_III.values():  # e_p + e_f = RMSE to the printed digits
        assert row["e_p_deg"] + row["e_f_N"] == pytest.approx(row["rmse"], abs=2e-3)


def test_force_error_over_the_last_second_is_the_largest_deviation_there():
    r = synthetic(n=10001)
    m = paper_metrics(r)
    t = np.asarray(r.t)
    last = t >= t[-1] - 1.0 - 1e-9
    expected = np.max(np.abs(np.asarray(r["contact_force"])[last] - r.controller.desired_force))
    assert m.force_error_last_max_N == pytest.approx(expected, rel=1e-15)


def _hand_contact_windows(t, track, force, t_contact, t_p=4.5, f_d=20.0):
    """e_p, e_f of t_c = "contact" by hand: position window [0, t_contact] (all samples
    without a contact), force window [max(t_p, t_contact), t_f] ([t_p, t_f] without one)."""
    tol = 1e-6 * T
    end = t_contact if math.isfinite(t_contact) else np.inf
    start = max(t_p, t_contact) if math.isfinite(t_contact) else t_p
    pos = sum(track[k] ** 2 for k in range(t.size) if t[k] <= end + tol)
    frc = sum((f_d - force[k]) ** 2 for k in range(t.size) if t[k] >= start - tol)
    return math.sqrt(pos * T / T_F), math.sqrt(frc * T / T_F)


@pytest.mark.parametrize("t_contact", [2.05, 3.0, 6.25, math.nan])
def test_contact_windows_follow_the_first_contact(t_contact):
    t = np.arange(101) * T
    track = 0.5 + 0.1 * np.sin(t)  # deg, non-constant so every sample counts differently
    force = 20.0 - 3.0 * np.cos(t)
    events = [] if math.isnan(t_contact) else [
        (t_contact, "contact"), (t_contact + 0.3, "separation"), (t_contact + 0.5, "contact")]
    r = synthetic(track_deg=track, force=force, events=events)
    m = paper_metrics(r, t_c="contact")
    e_p, e_f = _hand_contact_windows(t, track, force, t_contact)
    assert m.e_p_deg == pytest.approx(e_p, rel=1e-12)
    assert m.e_f_N == pytest.approx(e_f, rel=1e-12)
    fixed = paper_metrics(r, t_c=3.0)
    if t_contact != 3.0:
        assert m.e_p_deg != fixed.e_p_deg  # the window did move
    else:
        assert m.e_p_deg == fixed.e_p_deg
    # everything else is the fixed windows' numbers
    for key in ("rmsv_V", "u_max_V", "t_contact_s", "n_separations", "force_final_N",
                "free_tracking_error_max_deg", "force_error_last_max_N"):
        a, b = getattr(m, key), getattr(fixed, key)
        assert a == b or (math.isnan(a) and math.isnan(b)), key


def test_contact_windows_validation():
    r = synthetic()
    with pytest.raises(ParameterError, match="t_c"):
        paper_metrics(r, t_c="contacts")
    with pytest.raises(ParameterError, match="t_p"):
        paper_metrics(r, t_c="contact", t_p=11.0)
