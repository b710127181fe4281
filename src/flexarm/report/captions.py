"""The report's figure captions: what each of our figures shows and the claim it checks.

Looked up by the figure's name in its section (``fig7``, ``fig14-lambda08``, ``bounds-paper-08``
…): the exact name first, then the name up to its first ``-``; a figure without a caption of its
own gets one naming its section (never just the file name).
"""

from __future__ import annotations

_STUDY = ("The nominal run is black and thicker, the perturbed runs in viridis shades; a run "
          "whose task failed (task verdicts) or that did not complete is dash-dotted and labelled "
          "'(task failed)'.")

CAPTIONS = {
    "table3": "Table III's criteria e_p, e_f and RMSV: the paper's numbers (grey) beside ours at "
              "λ = 0.8 (black) and 0.7 (green), with and without the observer. Checks the Table "
              "III claims: each number within 20 % of the paper's, and the smaller errors with "
              "DO.",
    "fig7": "Fig. 7, ours: the runs with DO at λ = 0.8 (black) and λ = 0.7 (green) — (a) θd and "
            "θt, (b) F_e and F_d = 20 N, (c) Γ_l, (d) σ, (e) applied u with the ±10 V limits. "
            "Checks §6.1: tracking before contact, contact at 3 s, F_e regulated to F_d, no "
            "saturation, σ reached.",
    "fig8": "Fig. 8, ours: the estimate λ̂ (eq. 24) of both runs against the true λ (dashed "
            "0.8, dash-dotted 0.7) and the first contact. Checks §6.1: λ̂ converges to λ.",
    "fig9": "Fig. 9, ours: the adaptive gains K_P, K_I, K_D (eq. 39) of both runs. Checks §6.1: "
            "the gains converge (relative change over the last second).",
    "fig10": "Fig. 10, ours (§6.2, F_d = 20 N): F_e, Γ_l, σ and u with the environment "
             "stiffness k_e and damping v_e changed by ±10 %. " + _STUDY + " Checks §6.2: the "
             "force error stays within the paper's 1.14 %.",
    "fig11": "Fig. 11, ours (§6.3): tracking, F_e, Γ_l and u with the tip mass changed by "
             "±25 % and ±50 %. " + _STUDY + " Checks §6.3: the largest free-motion deviation "
             "from the nominal run (about 0.7 deg in the paper) and zero steady-state force "
             "error.",
    "fig12": "Fig. 12, ours (§6.4): the panels of Fig. 11 with the motor inertia J and viscous "
             "friction v changed by ±20 %. " + _STUDY + " Checks §6.4: the largest free-motion "
             "deviation (0.8 deg at J_max, v_max in the paper) and zero steady-state force "
             "error.",
    "fig13": "Fig. 13, ours (§6.5): the panels of Fig. 11 with the tip mass ±25 % and the "
             "viscous friction ±10 %. " + _STUDY + " Checks §6.5: the largest free-motion "
             "deviation (about 0.5 deg in the paper) and zero steady-state force error.",
    "fig14": "Fig. 14, ours: the five panels of Fig. 7 with DO (black) and without DO (red). "
             "Checks §6.6: better tracking, a steadier force, less coupling-torque fluctuation, "
             "no chattering and a smoother voltage with DO.",
    "fig15": "Fig. 15, ours: the adaptive gains with DO (black) and without DO (red). Checks "
             "§6.6's note that without the observer the adaptation absorbs the friction (larger "
             "K_P).",
    "beam_vs_lumped": "Not in the paper: the controller designed on the lumped link, run on "
                      "the lumped plant (blue), a distributed-mass beam touched at λ = 0.8 "
                      "(orange) and at the tip (green): tip angle, F_e, u and λ̂. Checks that "
                      "the design carries over to the beam (force regulated, λ̂ to the true "
                      "point, which the bounded λ̂ cannot reach at the tip).",
    "realistic_sensing": "Not in the paper: ideal sensing against an encoder, a differenced "
                         "rate, Γ_l noise with offset and a delay, on the lumped and the beam "
                         "plant. Checks that the force regulation and λ̂ survive realistic "
                         "measurements.",
    "responses": "Not in the paper: the controllers compared on paper-08 — (a) tip angle with "
                 "θd dashed, (b) F_e with F_d dashed, (c) Γ_l, (d) u. Checks which controller "
                 "regulates the force to F_d and at what voltage (table below).",
    "bounds": "§4 conditions on a run: |ẽ| and |σ| (log scale, grey; black in the window of "
              "the bounds, shaded) against the bound γ of eq. (52) and the σ bound of eq. (53) "
              "(red dashed). Checks that the simulated signals stay under the paper's bounds.",
}

#: λ named in a figure's suffix (``fig14-lambda08`` → λ = 0.8)
_LAMBDA_SUFFIX = "-lambda"


def caption(name: str, section: str = "", title: str = "") -> str:
    """The caption of figure ``name`` of a section (see the module docstring)."""
    text = CAPTIONS.get(name) or CAPTIONS.get(name.split("-", 1)[0])
    if text is None:
        where = " ".join(p for p in (section, title) if p)
        what = name.replace("_", " ")
        return (f"Ours: {what} ({where}); the claims it checks are in the table below."
                if where else f"Ours: {what}.")
    if _LAMBDA_SUFFIX in name:
        tag = name.split(_LAMBDA_SUFFIX, 1)[1]
        if tag.isdigit():
            text = f"λ = {int(tag) / 10:g}. " + text
    return text
