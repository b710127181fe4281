"""One section of the reproduction report: its record, its figures as PNG, its failure line.

The report's builder (:mod:`.build`) and the section modules (:mod:`.comparison`,
:mod:`.stability`, :mod:`.tuning`) make their sections with :func:`make_section`.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field

from ..analysis.claims import StudyReport

#: what the paper's own figure for a section shows, in words (we have no image of it)
PAPER_FIGURES = {
    "table3": "Table III lists, for the APIDSMC equipped by DO and without DO, the criteria "
              "of eqs. (54)–(55): 0.3132, 0.2422, 0.554, 1.8618 with DO and 0.6520, 0.8060, "
              "1.4580, 7.9284 without (read as e_p [deg], e_f [N], RMSE, RMSV [V]). Our "
              "figure sets the paper's numbers beside ours.",
    "nominal": "Fig. 7 (five panels over 0–10 s): (a) the desired trajectory θd of eq. (56) "
               "(0 → 30 deg by t = 4 s) and the tip angle, which follows it; (b) the contact "
               "force, zero until the collision at t = 3 s, then regulated to F_d = 20 N; (c) "
               "the coupling torque; (d) the sliding surface during the reaching phase; (e) "
               "the control voltage, well inside ±10 V. Fig. 8: the estimated contact-point "
               "length converging to the true one after the impact. Fig. 9: the adaptive gains "
               "K_P, K_I, K_D converging to constants.",
    "environment": "Fig. 10 (λ = 0.8, contact phase): (a) contact force regulated to 20 N, "
                   "(b) coupling torque, (c) sliding surface, (d) control voltage, with the "
                   "environment stiffness and damping changed by 10 %; the text reports at "
                   "most 1.14 % force error for F_d = 15, 20 and 25 N.",
    "payload": "Fig. 11: (a) trajectory tracking, (b) force, (c) coupling torque, (d) voltage "
               "for tip masses m_n ± 0.5 m_n; the largest free-motion deviation from the "
               "nominal run is about 0.7 deg (at m_min) and the force has zero steady-state "
               "error.",
    "motor": "Fig. 12: the same four panels with the motor inertia J and viscous friction v "
             "changed by 20 %; largest free-motion deviation 0.8 deg at J_max, v_max; zero "
             "steady-state force error.",
    "payload-motor": "Fig. 13: the same four panels for m_n ± 0.25 m_n together with "
                     "v_n ± 0.1 v_n; largest free-motion deviation about 0.5 deg (m_min, "
                     "v_max), 0.6 deg in the conclusion; zero steady-state force error.",
    "observer-nominal": "Fig. 14: with DO (black) and without DO (red): (a) without DO the "
                        "tip cannot follow θd; (b) without DO the force oscillates about "
                        "F_d; (c) larger coupling-torque fluctuation without DO, especially "
                        "in free motion; (d) sliding surface without chattering; (e) a "
                        "smoother, smaller voltage with DO. Fig. 15: the adaptive gains of "
                        "the two controllers.",
    "observer": "§6.6 compares the APIDSMC with and without DO; the study extends the "
                "comparison beyond the nominal plant.",
    "beyond-design": "No figure in the paper: this is the paper's controller on plants it was "
                     "not designed on (a distributed-mass beam) and with realistic sensing.",
}

#: study duration in --quick mode [s] (must exceed t_p = 4.5 s)
QUICK_DURATION = 6.0


@dataclass
class Section:
    """One section of the report: a :class:`StudyReport` with its figures as PNG bytes."""

    key: str
    section: str
    title: str
    paper_figure: str
    study: StudyReport | None = None
    images: dict[str, bytes] = field(default_factory=dict)
    unavailable: str | None = None

    @property
    def claims(self):
        return self.study.claims if self.study is not None else []


#: colours of a report PNG: a 256-colour palette (octree: rare colours such as a study's
#: viridis shades keep their own entries) makes the page about 3× smaller than full-colour
#: PNGs (the page stays < 1.5 MB)
PNG_COLORS = 256


def render_png(fig, dpi: int = 100, colors: int = PNG_COLORS) -> bytes:
    """A matplotlib Figure as PNG bytes, quantised to a palette of ``colors`` (no dithering)."""
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    image = Image.open(io.BytesIO(buf.getvalue())).convert("RGB")
    palette = image.quantize(colors=colors, method=Image.Quantize.FASTOCTREE,
                             dither=Image.Dither.NONE)
    out = io.BytesIO()
    palette.save(out, format="PNG", optimize=True)
    return out.getvalue()


def make_section(key, section, title, study=None, unavailable=None) -> Section:
    """A :class:`Section` with the study's figures rendered to PNG (and freed)."""
    sec = Section(key=key, section=section, title=title, paper_figure=PAPER_FIGURES.get(key, ""),
                  study=study, unavailable=unavailable)
    if study is not None:
        sec.images = {name: render_png(fig) for name, fig in study.figures.items()}
        study.figures = {}  # rendered: let matplotlib free them
    return sec


def section_failure(exc: BaseException) -> str:
    """The line a section that raised shows instead of its content."""
    return f"section failed: {type(exc).__name__}: {' '.join(str(exc).split())}"
