"""Study files: written whole, resumed without redoing finished chunks, guarded by a key."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from flexarm.errors import ParameterError
from flexarm.studies import runner
from flexarm.studies.montecarlo import mc_plan
from flexarm.studies.runner import read_table, run_plan

DISTS = ["plant.link.tip_mass=rel(20%)"]


@pytest.fixture(scope="module")
def plan(short_base):
    return mc_plan(short_base, DISTS, samples=7, seed=11, chunk_size=2)


def test_files_and_manifest(plan, tmp_path):
    result = run_plan(plan, directory=tmp_path)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["key"] == plan.key() and manifest["n_runs"] == 7
    assert manifest["n_chunks"] == 4
    assert sorted(p.name for p in (tmp_path / "parts").iterdir()) == sorted(
        [f"part-{i:05d}.parquet" for i in range(4)] + [f"part-{i:05d}.json" for i in range(4)])
    table = pd.read_parquet(tmp_path / "runs.parquet")
    pd.testing.assert_frame_equal(table, result.table)
    assert table["run"].tolist() == list(range(7))
    assert {"plant.link.tip_mass", "seed", "sample", "e_p_deg", "status"} <= set(table.columns)
    assert json.loads((tmp_path / "summary.json").read_text())["n_runs"] == 7
    assert not list(tmp_path.rglob("*.tmp"))  # no temporary file left behind


def test_resume_keeps_finished_chunks_and_equals_a_full_run(plan, tmp_path, monkeypatch):
    full = run_plan(plan).table
    calls = []
    real = runner.run_kernels

    def dying(work, **kw):
        if len(calls) == 2:
            raise KeyboardInterrupt  # stands for a kill in the third chunk's kernel
        calls.append(work.start)
        return real(work, **kw)

    monkeypatch.setattr(runner, "run_kernels", dying)
    with pytest.raises(KeyboardInterrupt):
        run_plan(plan, directory=tmp_path)
    parts = sorted((tmp_path / "parts").glob("*.parquet"))
    assert len(parts) == 2 and not (tmp_path / "runs.parquet").exists()
    stamps = {p.name: p.stat().st_mtime_ns for p in parts}
    partial = read_table(tmp_path)
    assert len(partial) == 4

    monkeypatch.setattr(runner, "run_kernels", real)
    resumed = run_plan(plan, directory=tmp_path)
    assert resumed.resumed_chunks == 2 and resumed.computed_chunks == 2
    for p in parts:
        assert p.stat().st_mtime_ns == stamps[p.name]  # not redone
    pd.testing.assert_frame_equal(resumed.table, full, check_exact=True)
    again = run_plan(plan, directory=tmp_path)
    assert again.computed_chunks == 0
    pd.testing.assert_frame_equal(again.table, full, check_exact=True)


def test_another_study_in_the_same_directory_is_refused(plan, short_base, tmp_path):
    run_plan(plan, directory=tmp_path)
    other = mc_plan(short_base, DISTS, samples=7, seed=12, chunk_size=2)
    assert other.key() != plan.key()
    with pytest.raises(ParameterError, match="holds another study"):
        run_plan(other, directory=tmp_path)


def test_a_diverging_run_is_a_row_not_a_crash(short_base, tmp_path):
    from flexarm.studies.sweep import sweep_plan

    plan = sweep_plan(short_base, ["sim.divergence_angle=0.2,100.0"])
    table = run_plan(plan, directory=tmp_path).table
    assert table["status"].tolist() == ["diverged", "completed"]
    assert table["failure_time_s"][0] > 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["fractions"]["diverged"] == 0.5
    assert summary["not_completed"][0]["status"] == "diverged"


def test_traces_go_to_netcdf(short_base, tmp_path):
    import xarray as xr

    from flexarm.studies.sweep import sweep_plan

    plan = sweep_plan(short_base, ["controller.observer=true,false"], traces=True)
    result = run_plan(plan, directory=tmp_path)
    with xr.open_dataset(tmp_path / "traces" / "part-00000.nc", engine="h5netcdf") as ds:
        assert ds.sizes == {"run": 2, "time": short_base.sim.n_ticks + 1}
        assert float(ds["contact_force"].isel(run=0, time=-1)) == pytest.approx(
            float(result.table["force_final_N"][0]), rel=1e-12)
    resumed = run_plan(plan, directory=tmp_path)
    assert resumed.computed_chunks == 0 and resumed.traces.sizes["run"] == 2


def test_bad_workers_is_named(plan):
    with pytest.raises(ParameterError, match="workers = 0"):
        run_plan(plan, workers=0)


def test_resume_with_other_code_is_refused(plan, tmp_path):
    run_plan(plan, directory=tmp_path)
    path = tmp_path / "manifest.json"
    manifest = json.loads(path.read_text())
    assert manifest["code"] == runner._code_hash()
    manifest["code"] = "0123456789abcdef"
    path.write_text(json.dumps(manifest))
    with pytest.raises(ParameterError, match="other flexarm code"):
        run_plan(plan, directory=tmp_path)


def _damage_truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return "unreadable"


def _damage_schema(path):
    df = pd.read_parquet(path)
    df["e_p_deg"] = df["e_p_deg"].astype(str)  # same rows, another column type
    df.to_parquet(path, index=False)
    return "another schema"


def _damage_rows(path):
    df = pd.read_parquet(path)
    df.iloc[:1].to_parquet(path, index=False)  # a row lost
    return "1 rows, the plan's chunk has 2"


def _damage_values(path):
    df = pd.read_parquet(path)
    df.loc[0, "e_p_deg"] = float("nan")  # same schema and rows, one NaN run
    df.to_parquet(path, index=False)
    return "SHA-256"


def _damage_record(path):
    path.with_suffix(".json").unlink()  # a part file nobody recorded
    return "no record"


@pytest.mark.parametrize("damage", [_damage_truncate, _damage_schema, _damage_rows,
                                    _damage_values, _damage_record])
def test_resume_recomputes_damaged_parts_and_says_so(plan, tmp_path, damage, capsys):
    full = run_plan(plan).table
    run_plan(plan, directory=tmp_path)
    (tmp_path / "runs.parquet").unlink()
    parts = tmp_path / "parts"
    stamps = {p.name: p.stat().st_mtime_ns for p in parts.glob("*.parquet")}
    why = damage(parts / "part-00001.parquet")
    capsys.readouterr()
    resumed = run_plan(plan, directory=tmp_path)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "recomputing 1 damaged part: part-00001.parquet" in err[0], err
    assert why in err[0]
    assert resumed.resumed_chunks == 3 and resumed.computed_chunks == 1
    assert len(resumed.damaged_parts) == 1
    pd.testing.assert_frame_equal(resumed.table, full, check_exact=True)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "runs.parquet"), full,
                                  check_exact=True)
    for name, stamp in stamps.items():  # only the damaged part was rewritten
        assert (parts / name).stat().st_mtime_ns == stamp or name == "part-00001.parquet"
    # and the study is whole again: a second resume computes nothing, says nothing
    again = run_plan(plan, directory=tmp_path)
    assert again.computed_chunks == 0 and not capsys.readouterr().err


def test_damaged_traces_are_recomputed(short_base, tmp_path, capsys):
    from flexarm.studies.sweep import sweep_plan

    plan = sweep_plan(short_base, ["controller.observer=true,false"], traces=True)
    first = run_plan(plan, directory=tmp_path)
    nc = tmp_path / "traces" / "part-00000.nc"
    nc.write_bytes(nc.read_bytes()[:1000])
    capsys.readouterr()
    resumed = run_plan(plan, directory=tmp_path)
    assert "traces file differs" in capsys.readouterr().err
    assert resumed.computed_chunks == 1
    assert resumed.traces.equals(first.traces)
