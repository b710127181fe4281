"""Result files: NetCDF with units, integer mode flags, provenance; exact replay; atomic writes."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.io.results import (
    FORMAT,
    OutputError,
    atomic_write,
    check_writable,
    read_run,
    replay,
    write_csv,
    write_netcdf,
)
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario, scenario_from_dict

xr = pytest.importorskip("xarray")


@pytest.fixture(scope="module")
def short_run():
    s = apply_overrides(load_scenario("paper-08"), ["sim.duration=3.5", "metrics.t_p=3.2"])
    return s, run_scenario(s)


@pytest.fixture(scope="module")
def nc_file(short_run, tmp_path_factory):
    s, r = short_run
    return write_netcdf(r, s, tmp_path_factory.mktemp("nc") / "run.nc", command="pytest")


def test_every_variable_has_units_and_long_name(nc_file):
    ds = read_run(nc_file)
    for name in [*ds.coords, *ds.data_vars]:
        assert ds[name].attrs.get("units"), name
        assert ds[name].attrs.get("long_name"), name
    assert ds["time"].attrs["units"] == "s"
    assert ds["tip_angle"].attrs["units"] == "rad" and ds["contact_force"].attrs["units"] == "N"
    assert np.all(np.diff(ds["time"].values) > 0)


def test_mode_flags_are_integers(nc_file, short_run):
    ds = read_run(nc_file)
    for name in ("contact", "slip", "fict_contact", "event_kind"):
        assert ds[name].dtype == np.int8, name
        assert "flag_meanings" in ds[name].attrs
    _, r = short_run
    assert np.array_equal(ds["contact"].values, r["contact"].astype(np.int8))
    assert ds.sizes["event"] == len(r.events)


def test_provenance_attributes(nc_file, short_run):
    s, _ = short_run
    ds = read_run(nc_file)
    a = ds.attrs
    assert a["format"] == FORMAT and a["command"] == "pytest" and a["seed"] == 0
    assert scenario_from_dict(tomllib.loads(a["scenario_toml"])) == s
    v = json.loads(a["versions"])
    for key in ("flexarm", "numpy", "scipy", "numba", "xarray", "h5netcdf", "python"):
        assert v[key] and v[key] != "not installed", key
    assert a["created"].endswith("+00:00") and a["platform"] and a["method"] == "compiled"


def test_replay_is_bit_identical(nc_file):
    report = replay(nc_file)
    assert report.identical, report.mismatches
    expected = {"time", "tip_angle", "contact_force", "lambda_hat", "event_time"}
    assert expected <= set(report.compared)


def test_replay_notices_a_changed_scenario(nc_file, tmp_path):
    ds = read_run(nc_file)
    ds.attrs["scenario_toml"] = ds.attrs["scenario_toml"].replace("coulomb_torque = 1.0",
                                                                  "coulomb_torque = 1.01", 1)
    other = tmp_path / "other.nc"
    ds.to_netcdf(other, engine="h5netcdf")
    report = replay(other)
    assert not report.identical
    assert any(m.startswith("tip_angle:") for m in report.mismatches)


def test_not_a_result_file(tmp_path):
    plain = tmp_path / "plain.nc"
    xr.Dataset({"x": ("t", np.arange(3.0))}).to_netcdf(plain, engine="h5netcdf")
    with pytest.raises(ParameterError, match="not a flexarm result file"):
        read_run(plain)
    with pytest.raises(ParameterError, match="does not exist"):
        read_run(tmp_path / "missing.nc")


def test_csv_for_a_spreadsheet(short_run, tmp_path):
    import pandas as pd

    _, r = short_run
    path = write_csv(r, tmp_path / "run.csv")
    frame = pd.read_csv(path)
    assert frame.columns[0] == "time [s]" and "contact_force [N]" in frame.columns
    assert len(frame) == r.t.size
    assert np.array_equal(frame["tip_angle [rad]"].to_numpy(), r["tip_angle"])  # %.17g: exact


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.nc"
    target.write_text("old")

    def broken(tmp):
        tmp.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(target, broken)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc"]


def test_check_writable_names_the_path(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OutputError, match="cannot write output"):
        check_writable(blocker / "run.nc")
    with pytest.raises(OutputError, match="is a directory"):
        check_writable(tmp_path)
    assert check_writable(tmp_path / "new" / "run.nc").parent.is_dir()
