"""Shipped tuning problems (``flexarm tune SCENARIO --recipe NAME``).

``paper-claims`` asks whether any APIDSMC + DO gains meet the paper's §6.3–6.5 robustness
claims: the seven gains of Table II on log ranges (a decade each way), the worst case over
the corners of §6.3 (m ±25/50 %), §6.4 (J, v ±20 %) and §6.5 (m ±25 % × v ±10 %) of the
free-motion tracking error max |θd − θt| before contact (the batch kernel keeps no traces;
the paper's deviation from the nominal run is at most the sum of two such errors), every
run completed with its final force within 5 % of F_d (contact kept). The nominal Table III
metrics of every trial are recorded (``nominal.e_p_deg`` … in ``trials.parquet``) to compare
with Table II's gains.
"""

from __future__ import annotations

from ..errors import ParameterError

__all__ = ["RECIPES", "recipe"]

RECIPES: dict[str, dict] = {
    "paper-claims": {
        "params": ["controller.k_s=0.01:1:log", "controller.k0=0.2:20:log",
                   "controller.k1=0.25:25:log", "controller.eta1=2000:200000:log",
                   "controller.eta2=0.3:30:log", "controller.eta3=160:16000:log",
                   "controller.observer_gain=0.45:45:log"],
        "objective": "free_tracking_error_max_deg",
        "corners": "paper-claims",
        "robust": "worst",
        "max_force_error": 5.0,
    },
}


def recipe(name: str) -> dict:
    if name not in RECIPES:
        raise ParameterError(f"--recipe {name!r}: valid recipes are {', '.join(RECIPES)}")
    return dict(RECIPES[name])
