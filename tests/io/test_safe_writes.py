"""Safe writes: a failing NetCDF write is one error with no temp file left, stale temp files
of killed writers are cleaned, Ctrl-C exits 130, a study directory is held by one process."""

from __future__ import annotations

import errno
import os

import pytest
import typer

from flexarm import _atomic
from flexarm.errors import ParameterError
from flexarm.io.results import write_netcdf
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario

SHORT = apply_overrides(load_scenario("paper-08"), ["sim.duration=5.0"])


@pytest.fixture(scope="module")
def result():
    return run_scenario(SHORT)


def test_a_full_disk_during_a_netcdf_write_is_an_oserror_and_leaves_nothing(
        result, tmp_path, monkeypatch):
    def full(_fd):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(_atomic.os, "fsync", full)
    with pytest.raises(OSError, match="No space left"):
        write_netcdf(result, SHORT, tmp_path / "run.nc")
    assert list(tmp_path.iterdir()) == []


def test_the_netcdf_is_built_in_memory_and_reads_back(result, tmp_path):
    import xarray as xr

    path = write_netcdf(result, SHORT, tmp_path / "run.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds["contact_force"].values.tolist() == result["contact_force"].tolist()
    assert [p.name for p in tmp_path.iterdir()] == ["run.nc"]


def test_stale_temp_files_of_dead_writers_are_cleaned_on_the_next_write(tmp_path):
    dead = tmp_path / ".out.txt.999999999.deadbeef.tmp"       # no such pid
    mine = tmp_path / f".out.txt.{os.getpid()}.cafecafe.tmp"  # a live writer: kept
    other = tmp_path / ".other.txt.999999999.deadbeef.tmp"    # another target: kept
    for p in (dead, mine, other):
        p.write_text("partial")
    _atomic.atomic_write(tmp_path / "out.txt", lambda tmp: tmp.write_text("whole"))
    assert not dead.exists() and mine.exists() and other.exists()
    assert (tmp_path / "out.txt").read_text() == "whole"


def test_ctrl_c_is_one_line_and_exit_130(capsys):
    from flexarm.cli._common import _errors

    with pytest.raises(typer.Exit) as info, _errors(False):
        raise KeyboardInterrupt
    assert info.value.exit_code == 130
    assert capsys.readouterr().err == "flexarm: interrupted\n"


def test_a_failed_write_is_exit_1_in_one_line(capsys):
    from flexarm.cli._common import _errors

    with pytest.raises(typer.Exit) as info, _errors(False):
        raise OSError(errno.ENOSPC, "No space left on device")
    assert info.value.exit_code == 1
    err = capsys.readouterr().err
    assert err.startswith("flexarm: error: OSError:") and err.count("\n") == 1


def test_a_second_process_on_a_study_directory_is_refused_naming_the_holder(tmp_path):
    import subprocess
    import sys

    from flexarm.studies.lock import study_lock

    code = ("import sys; from flexarm.studies.lock import study_lock\n"
            f"with study_lock({str(tmp_path)!r}):\n print('held', flush=True); "
            "sys.stdin.readline()")
    holder = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(ParameterError, match=rf"in use by another flexarm study \(pid "
                                                 rf"{holder.pid} on "), study_lock(tmp_path):
            pass
    finally:
        holder.communicate("\n", timeout=60)
    with study_lock(tmp_path):  # free again once the holder is gone
        pass
