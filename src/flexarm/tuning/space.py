"""The search space: ``--param KEY=LOW:HIGH[:log|:int]`` or ``--param KEY=A,B,C``.

``KEY`` is any scenario key path (as ``flexarm run --set``: ``controller.k_s``,
``plant.link.tip_mass`` …; it is set on the design, see :mod:`flexarm.io.design`). A range
``LOW:HIGH`` is a float searched linearly, ``LOW:HIGH:log`` on a log scale (needs
0 < LOW), ``LOW:HIGH:int`` an integer; ``A,B,C`` a categorical list of TOML literals
(``true,false``, ``"signed","none"``, numbers).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from typing import Any, Literal

from ..errors import ParameterError

__all__ = ["Param", "check_space", "parse_param"]


@dataclass(frozen=True)
class Param:
    """One searched key: a float or integer range (``low``, ``high``, ``log``) or choices."""

    key: str
    kind: Literal["float", "int", "categorical"]
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    choices: tuple = ()

    def describe(self) -> str:
        if self.kind == "categorical":
            return f"{self.key}={','.join(map(_literal, self.choices))}"
        tail = ":log" if self.log else (":int" if self.kind == "int" else "")
        return f"{self.key}={self.low!r}:{self.high!r}{tail}"

    def suggest(self, trial):
        """Ask an Optuna trial for this key's value."""
        if self.kind == "categorical":
            return trial.suggest_categorical(self.key, list(self.choices))
        if self.kind == "int":
            return trial.suggest_int(self.key, int(self.low), int(self.high), log=self.log)
        return trial.suggest_float(self.key, self.low, self.high, log=self.log)

    def contains(self, value) -> bool:
        if self.kind == "categorical":
            return value in self.choices
        try:
            v = float(value)
        except (TypeError, ValueError):
            return False
        return self.low <= v <= self.high


def _literal(v) -> str:
    from ..io.scenario import format_value  # deferred: numba

    return format_value(v)


def _number(text: str, where: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ParameterError(f"{where}: {what} {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{where}: {what} {text!r} is not finite")
    return v


def _toml(text: str, where: str) -> Any:
    try:
        return tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        raise ParameterError(f"{where}: the choice {text.strip()!r} is not a TOML literal "
                             "(quote strings: \"signed\")") from None


def parse_param(text: str) -> Param:
    """Parse one ``--param`` (the key is checked against a scenario by :func:`check_space`)."""
    where = f"--param {text!r}"
    key, sep, raw = str(text).partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key or not raw:
        raise ParameterError(f"{where}: expected KEY=LOW:HIGH[:log|:int] or KEY=A,B,C, e.g. "
                             "controller.k_s=0.01:10:log")
    if ":" in raw and "," not in raw:
        parts = [p.strip() for p in raw.split(":")]
        scale = parts[2].lower() if len(parts) == 3 else "linear"
        if len(parts) not in (2, 3) or scale not in ("log", "int", "linear"):
            raise ParameterError(f"{where}: a range is LOW:HIGH, LOW:HIGH:log or LOW:HIGH:int")
        low = _number(parts[0], where, "LOW")
        high = _number(parts[1], where, "HIGH")
        if not low < high:
            raise ParameterError(f"{where}: LOW = {low!r} ≥ HIGH = {high!r}; valid range "
                                 "LOW < HIGH")
        if scale == "log" and not low > 0:
            raise ParameterError(f"{where}: a log range needs LOW > 0, got LOW = {low!r}")
        if scale == "int":
            if low != int(low) or high != int(high):
                raise ParameterError(f"{where}: an integer range needs integer bounds")
            return Param(key, "int", low, high)
        return Param(key, "float", low, high, log=scale == "log")
    choices = tuple(_toml(c, where) for c in raw.split(","))
    if len(choices) < 2:
        raise ParameterError(f"{where}: a categorical list needs at least two choices A,B")
    if len(set(map(repr, choices))) != len(choices):
        raise ParameterError(f"{where}: a choice is given twice")
    for c in choices:
        if not isinstance(c, (bool, int, float, str)):
            raise ParameterError(f"{where}: the choice {c!r} is not a number, bool or string")
    return Param(key, "categorical", choices=choices)


def check_space(base, params: list[Param]) -> dict[str, Any]:
    """Check every key on the scenario ``base`` (exists, accepts the bounds); returns the
    base values (the scenario's own gains, the first trial), clipped into the space."""
    from ..io.scenario import apply_overrides  # deferred: numba
    from ..studies.sweep import base_value  # deferred: numba

    if not params:
        raise ParameterError("tune: no search space (give at least one --param KEY=LOW:HIGH)")
    keys = [p.key for p in params]
    if len(set(keys)) != len(keys):
        raise ParameterError(f"tune: a --param key is given twice: {keys}")
    baseline: dict[str, Any] = {}
    for p in params:
        try:
            value = base_value(base, p.key)
        except (ParameterError, KeyError, AttributeError, TypeError) as exc:
            raise ParameterError(f"--param {p.key}: unknown key ({exc})") from None
        if p.kind == "categorical":
            probes = list(p.choices)
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"--param {p.key}: a range needs a numeric key; its "
                                     f"value is {value!r}")
            probes = [int(p.low), int(p.high)] if p.kind == "int" else [p.low, p.high]
        for v in probes:  # the scenario's validation names key, value and valid range
            apply_overrides(base, [f"{p.key}={_literal(v)}"])
        if p.kind == "int" and value is not None:
            value = int(round(float(value)))
        if not p.contains(value):  # the scenario's own value outside the space: nearest end
            value = (p.choices[0] if p.kind == "categorical"
                     else min(max(float(value), p.low), p.high))
        baseline[p.key] = value
    return baseline
