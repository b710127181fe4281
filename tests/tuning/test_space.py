"""--param parsing and its checks on a scenario; the uncertainty sets and aggregates."""

from __future__ import annotations

import pytest

from flexarm.errors import ParameterError
from flexarm.io.scenario import load_scenario
from flexarm.tuning.robust import aggregate, corner_variants, uncertainty_set
from flexarm.tuning.space import check_space, parse_param


@pytest.fixture(scope="module")
def base():
    return load_scenario("paper-08")


def test_ranges_and_choices():
    p = parse_param("controller.k_s=0.01:10:log")
    assert (p.kind, p.low, p.high, p.log) == ("float", 0.01, 10.0, True)
    assert parse_param("controller.k0 = 1:3").log is False
    assert parse_param("sim.substeps=1:4:int").kind == "int"
    c = parse_param('controller.feedforward="signed","none"')
    assert c.choices == ("signed", "none")
    assert parse_param("controller.observer=true,false").choices == (True, False)


@pytest.mark.parametrize(("text", "what"), [
    ("controller.k_s", "expected KEY=LOW:HIGH"),
    ("controller.k_s=2:1", r"LOW = 2.0 ≥ HIGH = 1.0"),
    ("controller.k_s=1:1", r"LOW < HIGH"),
    ("controller.k_s=0:1:log", r"log range needs LOW > 0"),
    ("controller.k_s=a:1", r"LOW 'a' is not a number"),
    ("controller.k_s=1:inf", r"not finite"),
    ("controller.k_s=1:2:cubic", r"LOW:HIGH:log"),
    ("controller.k_s=1.5:4:int", r"integer bounds"),
    ("controller.observer=true", r"at least two"),
    ("controller.observer=true,true", r"twice"),
    ("controller.feedforward=signed,none", r"TOML literal"),
])
def test_bad_params(text, what):
    with pytest.raises(ParameterError, match=what):
        parse_param(text)


def test_checked_on_the_scenario(base):
    got = check_space(base, [parse_param("controller.k_s=0.01:10:log"),
                             parse_param("controller.observer=true,false")])
    assert got == {"controller.k_s": 0.1, "controller.observer": True}
    with pytest.raises(ParameterError, match=r"controller\.nope: unknown key"):
        check_space(base, [parse_param("controller.nope=1:2")])
    with pytest.raises(ParameterError, match=r"k_s ≥ 0"):
        check_space(base, [parse_param("controller.k_s=-1:2")])
    with pytest.raises(ParameterError, match="given twice"):
        check_space(base, [parse_param("controller.k_s=1:2"), parse_param("controller.k_s=1:3")])
    with pytest.raises(ParameterError, match="no search space"):
        check_space(base, [])
    # the scenario's own value outside the range: the nearest end is the first trial
    assert check_space(base, [parse_param("controller.k_s=1:2")]) == {"controller.k_s": 1.0}


def test_aggregates():
    v = list(range(1, 21))
    assert aggregate(v, "worst") == 20
    assert aggregate(v, "mean") == 10.5
    assert aggregate(v, "cvar90") == 19.5          # mean of the worst 10 % (2 of 20)
    assert aggregate([3.0], "cvar90") == 3.0
    assert aggregate([1.0, float("nan")], "mean") != aggregate([1.0, float("nan")], "mean")
    with pytest.raises(ParameterError, match="worst, cvar90, mean"):
        aggregate(v, "median")


def test_corners_relative_to_the_scenario(base):
    c = corner_variants(base, "paper-claims")
    assert len(c) == 4 + 8 + 8                      # §6.3, §6.4, §6.5 without their nominal
    m = base.plant.link.tip_mass
    first = c[0].overrides[0]
    assert first.startswith("plant.link.tip_mass=")
    assert float(first.split("=")[1]) == pytest.approx(0.5 * m)
    assert len(corner_variants(base, "paper")) == 26 + 20
    with pytest.raises(ParameterError, match="valid values are paper"):
        corner_variants(base, "observer")
    u = uncertainty_set(base, dists=["plant.link.tip_mass=rel(10%)"], samples=2, seed=3)
    assert [v.label for v in u] == ["nominal", "sample 0", "sample 1"]
    assert u == uncertainty_set(base, dists=["plant.link.tip_mass=rel(10%)"], samples=2, seed=3)
    with pytest.raises(ParameterError, match="without --dist"):
        uncertainty_set(base, samples=2)
