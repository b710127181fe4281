"""Logs are read and checked: each bad one is one line naming the column and the row."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.identification.log import MIN_SAMPLES, read_log, write_log


def _good(n=200, dt=1e-3):
    t = np.arange(n) * dt
    return t, np.sin(t), {"motor_angle": 0.1 * t, "coupling_torque": np.cos(t)}


def test_a_log_round_trips_with_units_converted(tmp_path):
    t, u, sig = _good()
    log = read_log(write_log(tmp_path / "a.csv", t, u, sig))
    np.testing.assert_array_equal(log.t, t)
    np.testing.assert_array_equal(log.signals["coupling_torque"], sig["coupling_torque"])
    assert log.sample_time == pytest.approx(1e-3) and len(log) == 200
    # degrees at the edge: a [deg] header is converted to radians
    rows = zip(t, u, sig["motor_angle"], strict=True)
    lines = ["t [s],u [V],motor_angle [deg],extra"] + [
        f"{float(a)!r},{float(b)!r},{math.degrees(c)!r},x" for a, b, c in rows]
    (tmp_path / "d.csv").write_text("\n".join(lines) + "\n")
    deg = read_log(tmp_path / "d.csv")
    np.testing.assert_allclose(deg.signals["motor_angle"], sig["motor_angle"], rtol=1e-12)
    assert set(deg.signals) == {"motor_angle"}  # 'extra' is not a measured signal


def _csv(path, rows, header="time [s],voltage [V],motor_angle [rad]"):
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("make, needle", [
    (lambda t: [f"{x},0,{'nan' if i == 50 else 0}" for i, x in enumerate(t)],
     "column 'motor_angle', row 52: nan is not a finite number"),
    (lambda t: [f"{x if i != 80 else 0.0},0,0" for i, x in enumerate(t)],
     "column 'time', row 82: t = 0.0 s is not after"),
    (lambda t: [f"{x + (5e-4 if i >= 120 else 0)},0,0" for i, x in enumerate(t)],
     "column 'time', row 122: step"),
    (lambda t: [f"{x},0,abc" if i == 7 else f"{x},0,0" for i, x in enumerate(t)],
     "column 'motor_angle [rad]', row 9: 'abc' is not a number"),
    (lambda t: [f"{x},0,0" for x in t[:MIN_SAMPLES - 1]], f"a log needs at least {MIN_SAMPLES}"),
])
def test_a_bad_log_is_one_line_naming_column_and_row(tmp_path, make, needle):
    t = np.arange(200) * 1e-3
    with pytest.raises(ParameterError) as info:
        read_log(_csv(tmp_path / "bad.csv", make(t)))
    assert needle in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("header, needle", [
    ("time [s],motor_angle [rad]", "no voltage column"),
    ("voltage [V],motor_angle [rad]", "no time column"),
    ("time [s],voltage [V]", "no measured signal"),
    ("time [s],voltage [V],motor_angle [N]", "unit [N] is not one of"),
])
def test_a_log_missing_a_column_is_named(tmp_path, header, needle):
    rows = [",".join(["0.001"] * (header.count(",") + 1))] * 200
    with pytest.raises(ParameterError, match=needle.replace("[", r"\[")):
        read_log(_csv(tmp_path / "c.csv", rows, header))


def test_not_a_log_at_all(tmp_path):
    (tmp_path / "b.csv").write_bytes(bytes(range(256)) * 8)
    with pytest.raises(ParameterError, match=r"b\.csv: not a text"):
        read_log(tmp_path / "b.csv")
    with pytest.raises(ParameterError, match="does not exist"):
        read_log(tmp_path / "none.csv")
