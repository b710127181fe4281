"""A study's run table as the report shows it: units in the column headers, no filler columns.

* a column whose every value is the same as shown (4 significant digits) or empty is left
  out; the constant ones with a value are named once above the table ("same in every run:
  …"), the empty ones not at all;
* a header gets its unit: a metric from the suffix of its name (``e_p_deg`` → ``[deg]``,
  ``force_error_final_pct`` → ``[%]``), a scenario key from its field's description in the
  parameter classes (``plant.link.tip_mass`` → ``[kg]``), a relative change (``…:pct``) ``[%]``.
"""

from __future__ import annotations

import re

#: metric-name suffix → unit (longest suffix first)
SUFFIX_UNITS = (("_deg_s", "deg/s"), ("_V_per_s", "V/s"), ("_deg", "deg"), ("_Nm", "N·m"),
                ("_pct", "%"), ("_N", "N"), ("_V", "V"), ("_s", "s"))

#: names the suffix rule would get wrong or cannot know (None: no unit shown)
NAMED_UNITS = {"rmse": "deg+N", "n_separations": "count", "lambda_hat_final": "-",
               "k_s": None}  # k_s: the sliding gain, not a time

#: identity and bookkeeping columns never listed as "same in every run"
_BOOKKEEPING = ("seed", "sample", "message", "failure_time_s", "verdict_failures",
                "nominal_run")

_UNIT_IN_DESCRIPTION = re.compile(r"\[([^\[\]]+)\]\s*$")


def _key_unit(name: str) -> str | None:
    from ..io.schema import _field_at  # deferred: numba

    try:
        info, _ = _field_at(tuple(name.split(".")))
    except Exception:  # not a scenario key
        return None
    match = _UNIT_IN_DESCRIPTION.search(getattr(info, "description", None) or "")
    return match.group(1) if match else None


def unit_of(name: str) -> str | None:
    """The unit of a run-table column (None when it has none: a label, a verdict, a count)."""
    name = str(name)
    if name.endswith(":pct"):
        return "%"
    if name in NAMED_UNITS:
        return NAMED_UNITS[name]
    if "." in name:
        return _key_unit(name)
    for suffix, unit in SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return None


def header(name: str) -> str:
    """``name [unit]``, or the name alone."""
    unit = unit_of(name)
    return f"{name} [{unit}]" if unit else str(name)


def shown(value) -> str:
    """A cell as the report writes it (floats to 4 significant digits)."""
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _constant(column) -> tuple[bool, object]:
    """(whether every shown value is the same or empty, that value); compared as shown, so a
    metric equal to 4 digits in every run is filler too."""
    values = column.dropna()
    if values.astype(str).str.strip().eq("").all():
        return True, None  # empty
    distinct = {shown(v) for v in values.tolist()}
    return (len(distinct) == 1 and len(values) == len(column)), values.iloc[0]


def run_table(table):
    """(the table to show, {column: value} of the constant columns worth naming)."""
    if len(table) < 2:
        return table.rename(columns=header), {}
    keep, same = [], {}
    for name in table.columns:
        constant, value = _constant(table[name])
        if not constant:
            keep.append(name)
        elif value is not None and name not in _BOOKKEEPING:
            same[header(name)] = value
    return table[keep].rename(columns=header), same
