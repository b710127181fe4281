"""The paper's figures draw the run's own data, into given axes, without pyplot or show()."""

from __future__ import annotations


import numpy as np
import pytest

from flexarm.figures import runs as plots
from flexarm.io.scenario import apply_overrides, load_scenario, run_scenario
from flexarm.params import DEG_PER_RAD


@pytest.fixture(scope="module")
def pair():
    s = apply_overrides(load_scenario("paper-08"), ["sim.duration=4.0", "metrics.t_p=3.5"])
    with_do = run_scenario(s)
    without = run_scenario(apply_overrides(s, ["controller.observer=false"]))
    return with_do, without


def _line(ax, label):
    for line in ax.get_lines():
        if line.get_label() == label:
            return line
    raise AssertionError(f"no line {label!r} in {[ln.get_label() for ln in ax.get_lines()]}")


def test_fig7_panels_hold_the_signals_in_display_units(pair):
    r, _ = pair
    fig = plots.fig7(r)
    assert len(fig.axes) == 5
    tip = _line(fig.axes[0], "θt")
    np.testing.assert_array_equal(tip.get_xdata(), r.t)
    np.testing.assert_allclose(tip.get_ydata(), r["tip_angle"] * DEG_PER_RAD, rtol=1e-15)
    np.testing.assert_array_equal(_line(fig.axes[1], "F_e").get_ydata(), r["contact_force"])
    np.testing.assert_array_equal(_line(fig.axes[2], "Γ_l").get_ydata(), r["coupling_torque"])
    np.testing.assert_allclose(_line(fig.axes[3], "σ").get_ydata(), r["sigma"] * DEG_PER_RAD)
    np.testing.assert_array_equal(_line(fig.axes[4], "u").get_ydata(), r["applied_voltage"])
    assert fig.axes[1].get_ylabel() == "force [N]"
    assert fig.axes[0].get_ylabel() == "angle [deg]"


def test_fig8_and_fig9_show_the_estimate_and_the_gains(pair):
    r, _ = pair
    f8 = plots.fig8(r)
    ys = [ln.get_ydata() for ln in f8.axes[0].get_lines()]
    assert any(np.array_equal(y, r["lambda_hat"]) for y in ys)
    f9 = plots.fig9(r)
    assert len(f9.axes) == 3
    for ax, key in zip(f9.axes, ("K_P", "K_I", "K_D"), strict=True):
        assert np.array_equal(ax.get_lines()[0].get_ydata(), r[key])


def test_fig14_and_fig15_overlay_both_runs_with_the_paper_colours(pair):
    with_do, without = pair
    f14 = plots.fig14(with_do, without)
    a = _line(f14.axes[0], "θt with DO")
    b = _line(f14.axes[0], "θt without DO")
    assert a.get_color() == "black" and b.get_color() == "red"
    assert not np.array_equal(a.get_ydata(), b.get_ydata())
    f15 = plots.fig15(with_do, without)
    assert [ln.get_label() for ln in f15.axes[0].get_lines()] == ["with DO", "without DO"]


def test_given_axes_are_used_and_a_wrong_count_is_refused(pair):
    from matplotlib.figure import Figure

    r, _ = pair
    fig = Figure()
    axes = fig.subplots(3, 1)
    assert plots.fig9(r, axes=axes) is fig
    assert all(len(ax.get_lines()) == 1 for ax in axes)
    with pytest.raises(ValueError, match="fig7: axes must be 5"):
        plots.fig7(r, axes=axes)


def test_no_pyplot_no_show(pair, monkeypatch):
    import matplotlib

    monkeypatch.setattr(matplotlib, "use", lambda *a, **k: pytest.fail("backend switched"))
    plots.fig14(*pair)
    plots.fig7(pair[0])
    # the module itself never imports pyplot
    import inspect

    assert "pyplot" not in inspect.getsource(plots).replace("without :mod:`matplotlib.pyplot`", "")


def test_save_figures_writes_whole_files_and_leaves_no_temporaries(pair, tmp_path):
    written = plots.save_figures(pair, tmp_path / "figs")
    assert [p.name for p in written] == ["fig14.png", "fig15.png"]
    for p in written:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["fig14.png", "fig15.png"]
    with pytest.raises(TypeError, match="save_figures"):
        plots.save_figures(42, tmp_path)


def _stamp(fig):
    texts = [t for t in fig.texts if t.get_gid() == plots.STAMP_GID]
    assert len(texts) == 1
    return texts[0]


def test_every_figure_is_stamped_with_its_scenario_outside_the_data(pair):
    with_do, without = pair
    figs = {"fig7": plots.fig7(with_do), "fig8": plots.fig8(with_do), "fig9": plots.fig9(with_do),
            "fig14": plots.fig14(with_do, without), "fig15": plots.fig15(with_do, without)}
    for name, fig in figs.items():
        text = _stamp(fig)
        want = "λ = 0.8, F_d = 20 N, apidsmc, " + ("DO on / DO off" if name in ("fig14", "fig15")
                                                   else "DO on")
        assert text.get_text() == want, name
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        renderer = FigureCanvasAgg(fig).get_renderer()
        fig.draw(renderer)
        box = text.get_window_extent(renderer)
        assert 0 <= box.x0 and box.x1 <= fig.bbox.x1 and 0 <= box.y0, name  # on the page
        for ax in fig.axes:
            assert not box.overlaps(ax.bbox), f"{name}: the stamp covers a panel"
    other = apply_overrides(load_scenario("paper-07"), ["controller.desired_force=15"])
    assert plots.scenario_stamp(other) == "λ = 0.7, F_d = 15 N, apidsmc, DO on"


def test_a_figure_drawn_into_given_axes_is_not_stamped(pair):
    from matplotlib.figure import Figure

    fig = Figure()
    plots.fig8(pair[0], ax=fig.subplots())
    assert fig.texts == []


def test_study_figures_mark_failed_runs_and_keep_the_legend_off_the_data():
    import xarray as xr

    t = np.linspace(0.0, 1.0, 11)
    runs = [0, 1, 2, 3]
    data = {name: (("run", "time"), np.outer(np.arange(1, 5), t))
            for name in ("tip_angle", "contact_force", "coupling_torque", "applied_voltage",
                         "theta_d", "sigma")}
    traces = xr.Dataset(data, coords={"run": runs, "time": t})
    scenario = load_scenario("paper-08")
    fig = plots.fig11(traces, runs, ["a", "b", "c", "nominal"], nominal=3, failed={1},
                      scenario=scenario)
    lines = {ln.get_label(): ln for ln in fig.axes[1].get_lines()}
    assert lines["F_e b (task failed)"].get_linestyle() == "-."
    assert lines["F_e a"].get_linestyle() == "-"
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    legend = fig.axes[0].get_legend()
    assert legend.get_window_extent(renderer).x0 >= fig.axes[0].bbox.x1  # beside, not on it
    assert any(t.get_text() == "F_e b (task failed)" or t.get_text() == "θt b (task failed)"
               for t in legend.get_texts())
    assert _stamp(fig).get_text() == "base scenario: λ = 0.8, F_d = 20 N, apidsmc, DO on"
