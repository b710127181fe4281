"""The objective parser: what it computes, and everything it refuses (never eval)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.sim.batch import METRIC_NAMES
from flexarm.tuning.expr import MAX_LENGTH, parse_objective

M = {"e_p_deg": 0.5, "rmsv_V": 4.0, "e_f_N": 2.0, "time_saturated_s": 0.0}


def value(text, metrics=M):
    return parse_objective(text, METRIC_NAMES).evaluate(metrics)


@pytest.mark.parametrize(("text", "expected"), [
    ("e_p_deg+0.1*rmsv_V", 0.9),
    ("e_p_deg - e_f_N / 4", 0.0),
    ("-e_p_deg", -0.5),
    ("+e_p_deg", 0.5),
    ("e_f_N ** 2", 4.0),
    ("2 * (e_p_deg + 1)", 3.0),
    ("max(e_p_deg, e_f_N, 1)", 2.0),
    ("min(e_p_deg, e_f_N)", 0.5),
    ("abs(e_p_deg - e_f_N)", 1.5),
    ("1e-3 * rmsv_V", 0.004),
    ("  e_p_deg  ", 0.5),
])
def test_values(text, expected):
    assert value(text) == pytest.approx(expected)


def test_arrays_and_names():
    obj = parse_objective("e_p_deg + 0.1*rmsv_V + e_p_deg", METRIC_NAMES)
    assert obj.names == ("e_p_deg", "rmsv_V")
    out = obj.evaluate({"e_p_deg": np.array([1.0, 2.0]), "rmsv_V": np.array([10.0, 0.0])})
    np.testing.assert_allclose(out, [3.0, 4.0])


def test_nan_and_division_by_zero_give_numbers_not_errors():
    import ast

    from flexarm.tuning.expr import Objective

    def unchecked(text):  # evaluated as a tree, past the parse-time checks below
        return Objective(text, ast.parse(text, mode="eval"), ("e_p_deg",)).evaluate(M)

    assert math.isnan(unchecked("e_p_deg / 0 * 0"))
    assert math.isinf(value("e_p_deg / time_saturated_s"))   # M: never saturated
    assert math.isinf(unchecked("10.0 ** 400 + e_p_deg"))   # floats: no giant integers


@pytest.mark.parametrize(("text", "why"), [
    ("e_p_deg / 0 * 0", "never finite"),
    ("10.0 ** 400 + e_p_deg", "never finite"),
    ("9**9**9**9", "reads no metric"),
    ("2.5", "reads no metric"),
    ("0 * e_p_deg + 1", "cannot rank trials"),
    ("e_p_deg - e_p_deg", "cannot rank trials"),
])
def test_an_objective_that_cannot_rank_trials_is_refused(text, why):
    with pytest.raises(ParameterError, match=why):
        parse_objective(text, METRIC_NAMES)


@pytest.mark.parametrize("text", ["max(e_p_deg, 1)", "min(e_f_N, 0.5) + rmsv_V",
                                  "e_p_deg / time_saturated_s", "abs(e_p_deg - 1) ** 0.5"])
def test_objectives_that_rank_are_kept(text):
    assert parse_objective(text, METRIC_NAMES).names


@pytest.mark.parametrize(("text", "what"), [
    ("__import__('os').system('true')", r"call __import__"),
    ("e_p_deg.__class__", r"Attribute"),
    ("().__class__.__bases__[0]", r"Subscript|Attribute"),
    ("eval('1')", r"call eval"),
    ("open('x')", r"call open"),
    ("e_p_deg[0]", r"Subscript"),
    ("lambda: 1", r"Lambda"),
    ("[x for x in ()]", r"ListComp"),
    ("'abc'", r"not a number"),
    ("True", r"not a number"),
    ("e_p_deg if 1 else 2", r"IfExp"),
    ("e_p_deg < 1", r"Compare"),
    ("e_p_deg and rmsv_V", r"BoolOp"),
    ("e_p_deg // 2", r"FloorDiv"),
    ("e_p_deg % 2", r"Mod"),
    ("~1", r"Invert"),
    ("not e_p_deg", r"Not"),
    ("x := 1", r"not an expression|NamedExpr"),
    ("max(e_p_deg, key=abs)", r"keyword"),
    ("max(*e_p_deg)", r"arguments|starred"),
    ("abs(e_p_deg, 1)", r"one argument"),
    ("max(e_p_deg)", r"two or more"),
    ("max", r"unknown metric 'max' \(a function name must be called\)"),
    ("nope + 1", r"unknown metric 'nope'.*e_p_deg"),
    ("e_p_deg +", r"not an expression"),
    ("", r"empty"),
    ("import os", r"not an expression"),
    ("e_p_deg; 1", r"not an expression"),
    ("(1).real", r"Attribute"),
    ("abs.__call__(1)", r"call abs.__call__"),
    ("{}", r"Dict"),
    ("f'{e_p_deg}'", r"JoinedStr"),
])
def test_refused_with_a_clear_error(text, what):
    with pytest.raises(ParameterError, match=what) as info:
        parse_objective(text, METRIC_NAMES)
    assert "--objective" in str(info.value)


def test_too_long_and_not_text():
    with pytest.raises(ParameterError, match=rf"≤ {MAX_LENGTH}"):
        parse_objective("e_p_deg+" * 100 + "1", METRIC_NAMES)
    with pytest.raises(ParameterError, match="text expression"):
        parse_objective(3, METRIC_NAMES)


def test_nothing_is_evaluated_while_parsing(monkeypatch):
    import builtins

    def boom(*a, **k):  # pragma: no cover - must not be reached
        raise AssertionError("eval called")

    monkeypatch.setattr(builtins, "eval", boom)
    assert parse_objective("e_p_deg*2", METRIC_NAMES).evaluate(M) == 1.0
