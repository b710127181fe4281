"""The paper's figures draw the run's own data, into given axes, without pyplot or show()."""

from __future__ import annotations


import numpy as np
import pytest

from flexarm import plots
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
