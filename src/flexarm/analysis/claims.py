"""Claims of the paper checked against our runs: the common currency of studies and the report.

A study (``flexarm.studies``), the beyond-the-design-model evaluation
(``flexarm.evaluation``) and the nominal scenarios each return a :class:`StudyReport`;
the reproduction report (``flexarm report``) lays them out without knowing how they
were computed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

Verdict = Literal["reproduced", "differs", "not supported", "not checked"]
VERDICTS: tuple[str, ...] = ("reproduced", "differs", "not supported", "not checked")


@dataclass(frozen=True)
class Claim:
    """One statement of the paper beside our figure.

    ``verdict`` is ``"reproduced"`` when our number agrees within ``tolerance``;
    ``"differs"`` when it does not (``reason`` says why, when known);
    ``"not supported"`` when our run contradicts the statement itself (e.g. the paper
    says "negligible" and we measure a large effect).
    """

    section: str          # where the paper states it, e.g. "§6.3" or "Table III"
    text: str             # the claim, quoted or closely paraphrased
    paper: str            # the paper's number(s), as printed
    ours: str             # our number(s), with units
    verdict: Verdict
    tolerance: str = ""   # what "reproduced" was judged against
    reason: str = ""      # why it differs, when known

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"Claim.verdict = {self.verdict!r}: must be one of {VERDICTS}")


@dataclass
class StudyReport:
    """What one study produced: its claims, figures (matplotlib Figures by name) and runs."""

    name: str
    section: str
    title: str
    claims: list[Claim] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)   # name → matplotlib Figure
    table: Any = None                                        # pandas.DataFrame, one row per run
    notes: list[str] = field(default_factory=list)           # plain-language reading
