"""The same study on a Dask cluster (each task one serial compiled batch) equals the local run."""

from __future__ import annotations

import pandas as pd
import pytest

from flexarm.studies.montecarlo import mc_plan
from flexarm.studies.runner import run_plan

distributed = pytest.importorskip("distributed")

DISTS = ["plant.link.tip_mass=rel(30%)", "plant.motor.viscous_friction=rel(15%)"]


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                       dashboard_address=":0")
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_dask_equals_local_bit_for_bit(short_base, client, tmp_path):
    plan = mc_plan(short_base, DISTS, samples=10, seed=5, chunk_size=3)
    local = run_plan(plan).table
    remote = run_plan(plan, scheduler=client, directory=tmp_path)
    assert remote.computed_chunks == 4
    pd.testing.assert_frame_equal(remote.table, local, check_exact=True)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "runs.parquet"), local,
                                  check_exact=True)


def test_dask_traces_equal_local(short_base, client):
    from flexarm.studies.sweep import sweep_plan

    plan = sweep_plan(short_base, ["controller.observer=true,false"], traces=True,
                      chunk_size=1)
    local = run_plan(plan)
    remote = run_plan(plan, scheduler=client)
    pd.testing.assert_frame_equal(remote.table, local.table, check_exact=True)
    assert remote.traces.equals(local.traces)


def test_local_cluster_of_processes(short_base):
    """``scheduler="local"``: a LocalCluster of 2 worker processes (≈ 3 s: they load numba)."""
    plan = mc_plan(short_base, DISTS, samples=6, seed=9, chunk_size=2)
    local = run_plan(plan).table
    remote = run_plan(plan, scheduler="local", workers=2).table
    pd.testing.assert_frame_equal(remote, local, check_exact=True)


def test_failed_connect_leaves_dask_config_alone(short_base):
    """A scheduler that cannot be reached is bad input, and changes nothing in the process:
    a later dask computation (xarray writing a study's traces) still runs where it did."""
    import dask

    from flexarm.errors import ParameterError

    plan = mc_plan(short_base, DISTS, samples=2, seed=1, chunk_size=2)
    before = dask.config.get("scheduler", None)
    with pytest.raises(ParameterError, match="cannot connect to a Dask scheduler"):
        run_plan(plan, scheduler="bogus::")
    assert dask.config.get("scheduler", None) == before


def test_failed_connect_leaves_no_client_behind():
    """The client that failed to connect is closed at once: the process exits cleanly, with
    nothing on stderr (it used to wait 40 s at exit for a stopped event loop, then print a
    TimeoutError from Client.__del__)."""
    import subprocess
    import sys

    code = ("from flexarm.errors import ParameterError\n"
            "from flexarm.studies.runner import _connect\n"
            "try:\n    _connect('bogus::', None)\n"
            "except ParameterError as exc:\n    print(exc)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "cannot connect to a Dask scheduler" in r.stdout
    assert r.stderr == ""
