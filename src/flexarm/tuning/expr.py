"""A safe objective expression: metric names, numbers, + − × ÷ **, unary minus, max/min/abs.

The text is parsed with :mod:`ast` and every node checked against a whitelist; it is then
evaluated by walking that tree (never ``eval``/``compile`` of user text). Anything else —
attribute access, subscripts, names that are not metrics, calls other than ``max``/``min``/
``abs``, keywords, comprehensions, strings — is refused with a :class:`ParameterError`
naming the offending piece and what is allowed.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["MAX_LENGTH", "Objective", "parse_objective"]

MAX_LENGTH = 500
_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}
_FUNCS = {"max": np.maximum, "min": np.minimum, "abs": np.abs}
_ALLOWED = "metric names, numbers, + - * / **, unary minus, max(…), min(…), abs(…)"


@dataclass(frozen=True)
class Objective:
    """A parsed objective: ``evaluate(metrics)`` on scalars or arrays of runs."""

    text: str
    tree: ast.Expression
    names: tuple[str, ...]   # the metric names it reads, in order of first use

    def evaluate(self, metrics: Mapping[str, object]):
        """The value for a dict of metric values (floats or equal-length arrays)."""
        with np.errstate(all="ignore"):
            out = _eval(self.tree.body, metrics)
        return float(out) if np.ndim(out) == 0 else np.asarray(out, dtype=float)

    def __str__(self) -> str:
        return self.text


def _err(text: str, what: str) -> ParameterError:
    return ParameterError(f"--objective {text!r}: {what}; allowed: {_ALLOWED}")


def parse_objective(text: str, metrics: Iterable[str]) -> Objective:
    """Parse ``text`` (e.g. ``'e_p_deg + 0.1*rmsv_V'``) over the metric names ``metrics``."""
    if not isinstance(text, str):
        raise ParameterError(f"--objective {text!r}: expected a text expression")
    if not text.strip():
        raise ParameterError("--objective '': empty; give e.g. 'e_p_deg+0.1*rmsv_V'")
    if len(text) > MAX_LENGTH:
        raise ParameterError(f"--objective: {len(text)} characters; valid range ≤ {MAX_LENGTH}")
    known = tuple(metrics)
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise _err(text, f"not an expression ({exc.msg})") from None
    names: list[str] = []
    _check(tree.body, text, set(known), names)
    objective = Objective(text=text, tree=tree, names=tuple(names))
    _check_depends(objective)
    return objective


#: metric values an objective is tried on before any trial: each name its own value,
#: log-uniform in [1e-3, 1e3] (metrics are errors, voltages, times: mostly positive)
_PROBES = 16


def _check_depends(objective: Objective) -> None:
    """Refuse an objective that reads no metric, that is never finite (``e_p_deg/0``, an
    overflow) or that does not change with the metrics it reads (``0*e_p_deg``): a tuning
    on it would report a best trial chosen by nothing."""
    text = objective.text
    if not objective.names:
        raise _err(text, "it reads no metric: a constant does not depend on the gains")
    rng = np.random.default_rng(0)
    values = []
    for _ in range(_PROBES):
        probe = {n: float(10.0 ** rng.uniform(-3.0, 3.0)) for n in objective.names}
        values.append(objective.evaluate(probe))
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        raise _err(text, "it is never finite (tried on metric values from 1e-3 to 1e3: a "
                   "division by zero or an overflow?)")
    if len(set(finite)) == 1:
        raise _err(text, f"it is {finite[0]:g} whatever the metrics {', '.join(objective.names)}"
                   " (tried on values from 1e-3 to 1e3): it cannot rank trials")


def _check(node: ast.AST, text: str, known: set[str], names: list[str]) -> None:
    if isinstance(node, ast.Constant):
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise _err(text, f"the constant {v!r} is not a number")
        if not math.isfinite(v):
            raise _err(text, f"the number {v!r} is not finite")
        return
    if isinstance(node, ast.Name):
        if node.id not in known:
            hint = (" (a function name must be called)" if node.id in _FUNCS else "")
            raise _err(text, f"unknown metric {node.id!r}{hint}; metrics are "
                       f"{', '.join(sorted(known))}")
        if node.id not in names:
            names.append(node.id)
        return
    if isinstance(node, ast.BinOp):
        if type(node.op) not in _BINARY:
            raise _err(text, f"the operator {type(node.op).__name__} is not allowed")
        _check(node.left, text, known, names)
        _check(node.right, text, known, names)
        return
    if isinstance(node, ast.UnaryOp):
        if type(node.op) not in _UNARY:
            raise _err(text, f"the operator {type(node.op).__name__} is not allowed")
        _check(node.operand, text, known, names)
        return
    if isinstance(node, ast.Call):
        func = node.func
        if not (isinstance(func, ast.Name) and func.id in _FUNCS):
            what = ast.unparse(func) if hasattr(ast, "unparse") else type(func).__name__
            raise _err(text, f"the call {what}(…) is not allowed (only max, min, abs)")
        if node.keywords:
            raise _err(text, f"{func.id}(…) takes no keyword arguments")
        n = len(node.args)
        if (func.id == "abs" and n != 1) or (func.id != "abs" and n < 2):
            want = "one argument" if func.id == "abs" else "two or more arguments"
            raise _err(text, f"{func.id}(…) takes {want}, got {n}")
        for a in node.args:
            if isinstance(a, ast.Starred):
                raise _err(text, "starred arguments are not allowed")
            _check(a, text, known, names)
        return
    raise _err(text, f"{type(node).__name__} ({ast.unparse(node)!r}) is not allowed")


def _eval(node: ast.AST, metrics: Mapping[str, object]):
    if isinstance(node, ast.Constant):
        return float(node.value)
    if isinstance(node, ast.Name):
        return np.asarray(metrics[node.id], dtype=float)
    if isinstance(node, ast.BinOp):
        left, right = _eval(node.left, metrics), _eval(node.right, metrics)
        if isinstance(node.op, ast.Pow):
            # no giant integers and no complex numbers: floats (nan where undefined)
            return np.power(np.asarray(left, dtype=float), np.asarray(right, dtype=float))
        if isinstance(node.op, ast.Div):
            return np.divide(np.asarray(left, dtype=float), right)
        return _BINARY[type(node.op)](left, right)
    if isinstance(node, ast.UnaryOp):
        return _UNARY[type(node.op)](_eval(node.operand, metrics))
    if isinstance(node, ast.Call):
        f = _FUNCS[node.func.id]
        args = [_eval(a, metrics) for a in node.args]
        out = args[0] if f is np.abs else f(args[0], args[1])
        if f is np.abs:
            return np.abs(out)
        for a in args[2:]:
            out = f(out, a)
        return out
    raise AssertionError(f"unchecked node {type(node).__name__}")  # pragma: no cover
