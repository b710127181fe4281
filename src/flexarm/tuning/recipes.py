"""Shipped tuning problems (``flexarm tune SCENARIO --recipe NAME``).

``paper-claims`` asks whether any APIDSMC + DO gains meet the paper's §6.3–6.5 robustness
claims while keeping the nominal Table III metrics at least as good as Table II's:

* the seven gains of Table II on log ranges (about a decade each way), trial 0 Table II's;
* the claims' measure is max |θt − θt,nominal| before the first contact (the deviation of
  the tip from the nominal run's, :mod:`flexarm.studies.paper`). The batch kernel keeps no
  traces, so a trial bounds it by the triangle inequality with the kernel's free-motion
  tracking errors: max |θt − θt,nom| ≤ max |θd − θt| + max |θd − θt,nom| (each before its
  own contact, a window no shorter than the common one), i.e. the objective
  ``free_tracking_error_max_deg + nominal_free_tracking_error_max_deg``;
* each corner's bound is divided by its claim (``--corners payload:0.7,motor:0.8,
  payload-motor:0.6``: §6.3 m ±25/50 % ≤ 0.7°, §6.4 J, v ±20 % ≤ 0.8°, §6.5 m ±25 % ×
  v ±10 % ≤ 0.6°; a corner in two studies takes the smaller), and the worst is taken: a
  value ≤ 1 proves every claim holds; above 1 they may still hold (the bound is loose by
  up to the nominal run's own tracking error, see the traces of ``flexarm study``);
* every run completed (§6.4's "stable"), with its final force within 5 % of F_d (contact
  kept);
* ``--no-worse e_p_deg,e_f_N,rmse,rmsv_V``: the nominal run no worse on Table III's four
  metrics than Table II's gains, run in the same batch.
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
        "objective": "free_tracking_error_max_deg + nominal_free_tracking_error_max_deg",
        "corners": "payload:0.7,motor:0.8,payload-motor:0.6",
        "robust": "worst",
        "max_force_error": 5.0,
        "no_worse": ["e_p_deg", "e_f_N", "rmse", "rmsv_V"],
    },
}


def recipe(name: str) -> dict:
    if name not in RECIPES:
        raise ParameterError(f"--recipe {name!r}: valid recipes are {', '.join(RECIPES)}")
    return dict(RECIPES[name])
