"""``flexarm plot``: a saved run's figures and a study's (heatmap, line, histogram, ECDF), each
drawing the file's own numbers, failed runs marked, stamped with the scenario; bad input exit 2."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from flexarm.cli import app
from flexarm.io.results import write_netcdf
from flexarm.io.scenario import apply_overrides, run_scenario
from flexarm.params import DEG_PER_RAD
from flexarm.figures.runs import STAMP_GID
from flexarm.saved_figures import figures_of
from flexarm.figures.studies import failed_runs
from flexarm.studies.montecarlo import mc_plan
from flexarm.studies.runner import run_plan
from flexarm.studies.sweep import sweep_plan


def cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def _stamp(fig) -> str:
    """The stamp's text, checked to cover neither a panel nor a legend."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    texts = [t for t in fig.texts if t.get_gid() == STAMP_GID]
    assert len(texts) == 1, [t.get_text() for t in fig.texts]
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    box = texts[0].get_window_extent(renderer)
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]
    for other in [ax.bbox for ax in fig.axes] + [lg.get_window_extent(renderer)
                                                 for lg in legends]:
        assert not box.overlaps(other), "the stamp covers a panel or a legend"
    return texts[0].get_text()


@pytest.fixture(scope="module")
def grid_dir(short_base, tmp_path_factory):
    d = tmp_path_factory.mktemp("grid")
    plan = sweep_plan(short_base, ["plant.environment.contact_ratio=0.6,0.8",
                                   "controller.desired_force=15,20"])
    run_plan(plan, directory=d)
    return d


@pytest.fixture(scope="module")
def mc_dir(short_base, tmp_path_factory):
    d = tmp_path_factory.mktemp("mc")
    run_plan(mc_plan(short_base, ["plant.link.tip_mass=rel(40%)"], samples=6, seed=3),
             directory=d)
    return d


def test_a_saved_run_gives_its_figures_from_its_own_traces(short_base, tmp_path):
    s = apply_overrides(short_base, ["plant.environment.contact_ratio=0.7",
                                     "controller.desired_force=15"])
    r = run_scenario(s)
    path = write_netcdf(r, s, tmp_path / "run.nc")
    out = tmp_path / "figs"
    res = cli("plot", path, "-o", out)
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["fig7.png", "fig8.png", "fig9.png"]
    figs = figures_of(path)
    tip = next(ln for ln in figs["fig7"].axes[0].get_lines() if ln.get_label() == "θt")
    np.testing.assert_allclose(tip.get_ydata(), r["tip_angle"] * DEG_PER_RAD, rtol=1e-15)
    lam = next(ln for ln in figs["fig8"].axes[0].get_lines() if ln.get_label() == "λ̂")
    np.testing.assert_array_equal(lam.get_ydata(), r["lambda_hat"])
    # the first contact, from the stored events
    assert f"first contact {r.contact_time:.3f} s" in [ln.get_label() for ln in
                                                        figs["fig8"].axes[0].get_lines()]
    for fig in figs.values():
        assert _stamp(fig) == "λ = 0.7, F_d = 15 N, apidsmc, DO on"


def test_a_grid_sweep_gives_a_heatmap_of_the_table_with_failed_runs_marked(grid_dir, tmp_path):
    out = tmp_path / "figs"
    res = cli("plot", grid_dir, "-o", out, "--metric", "force_error_final_pct")
    assert res.exit_code == 0, res.output
    assert [p.name for p in out.iterdir()] == ["sweep-force_error_final_pct.png"]
    table = pd.read_parquet(grid_dir / "runs.parquet")
    fig = figures_of(grid_dir, ["force_error_final_pct"])["sweep-force_error_final_pct"]
    ax = fig.axes[0]
    image = np.ma.filled(ax.images[0].get_array(), np.nan)
    expected = table.pivot(index="plant.environment.contact_ratio",
                           columns="controller.desired_force",
                           values="force_error_final_pct").to_numpy()
    np.testing.assert_array_equal(image, expected)
    failed = failed_runs(table)
    marked = sum(t.get_text().endswith("✗") for t in ax.texts)
    assert marked == len(failed) and 0 < len(failed) < len(table) + 1
    assert _stamp(fig) == "base scenario: λ = 0.8, F_d = 20 N, apidsmc, DO on"


def test_a_sweep_over_one_key_is_a_line(short_base, tmp_path):
    plan = sweep_plan(short_base, ["plant.link.tip_mass=-20%,0%,+20%"])
    run_plan(plan, directory=tmp_path / "s")
    fig = figures_of(tmp_path / "s", ["e_p_deg"])["sweep-e_p_deg"]
    table = pd.read_parquet(tmp_path / "s" / "runs.parquet").sort_values("plant.link.tip_mass")
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_array_equal(line.get_xdata(), table["plant.link.tip_mass"])
    np.testing.assert_array_equal(line.get_ydata(), table["e_p_deg"])


def test_a_monte_carlo_gives_histograms_and_ecdfs_of_the_metrics(mc_dir, tmp_path):
    out = tmp_path / "figs"
    res = cli("plot", mc_dir, "-o", out)
    assert res.exit_code == 0, res.output
    assert {p.name for p in out.iterdir()} == {f"mc-{m}.png" for m in
                                               ("e_p_deg", "e_f_N", "rmsv_V",
                                                "force_error_final_pct")}
    table = pd.read_parquet(mc_dir / "runs.parquet")
    fig = figures_of(mc_dir, ["rmsv_V"])["mc-rmsv_V"]
    hist, cdf = fig.axes[:2]
    heights = sum(p.get_height() for p in hist.patches)
    assert heights == len(table)  # every completed run counted once (passed + failed stacked)
    ecdf = cdf.get_lines()[0]
    np.testing.assert_array_equal(ecdf.get_xdata(), np.sort(table["rmsv_V"]))
    np.testing.assert_allclose(ecdf.get_ydata(), np.arange(1, 7) / 6)
    assert "base scenario: λ = 0.8" in _stamp(fig)


@pytest.mark.parametrize("make, needle", [
    (lambda d: (d / "x.txt").write_text("hello") and d / "x.txt", "unknown file type '.txt'"),
    (lambda d: d, "not a study directory"),
    (lambda d: d / "missing.nc", "does not exist"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, make, needle):
    res = cli("plot", make(tmp_path), "-o", tmp_path / "out")
    assert res.exit_code == 2, res.output
    assert needle in res.output
    assert not (tmp_path / "out").exists()


def test_an_unknown_metric_names_the_valid_ones(grid_dir, tmp_path):
    res = cli("plot", grid_dir, "-o", tmp_path / "out", "--metric", "e_q")
    assert res.exit_code == 2
    text = " ".join(res.output.split())
    assert "--metric 'e_q': not a metric of this study" in text and "rmsv_V" in text
    assert "controller.desired_force" not in text.split("valid metrics are")[1]


def test_a_paper_study_directory_gives_its_metric_and_paper_figures(tmp_path):
    from flexarm.studies.paper import run_paper_study

    report = run_paper_study("payload", duration=5.0, directory=tmp_path / "p")
    figs = figures_of(tmp_path / "p", ["e_p_deg"])
    assert set(figs) == {"study-e_p_deg", "fig11"}
    line = figs["study-e_p_deg"].axes[0].get_lines()[0]
    table = report.table.sort_values("plant.link.tip_mass")
    np.testing.assert_allclose(line.get_xdata(), table["plant.link.tip_mass"])
    failed = failed_runs(report.table)
    labels = [ln.get_label() for ln in figs["fig11"].axes[0].get_lines()]
    assert sum(lab.endswith("(task failed)") for lab in labels) == len(failed)
    assert _stamp(figs["fig11"]).startswith("base scenario: λ = 0.8, F_d = 20 N")
