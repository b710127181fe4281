"""The outcome of a run, one enum for the kernel, the engine, batches and studies.

The kernel stores the integer value; results, tables and files store the string value
(``Status.COMPLETED == "completed"`` holds, it is a :class:`str` enum).
"""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    COMPLETED = "completed"  # the whole duration was simulated
    DIVERGED = "diverged"  # non-finite or out-of-bounds state or input; log ends before it
    FAILED = "failed"  # more mode switches within one sample than allowed (chattering)
    INVALID = "invalid"  # a study variant whose parameters were refused (never simulated)

    @property
    def code(self) -> int:
        """The integer the compiled kernel uses."""
        return _CODES[self]

    @classmethod
    def from_code(cls, code: int) -> Status:
        return _BY_CODE[int(code)]

    @property
    def meaning(self) -> str:
        return _MEANING[self]


_CODES = {Status.COMPLETED: 0, Status.DIVERGED: 1, Status.FAILED: 2, Status.INVALID: 3}
_BY_CODE = {v: k for k, v in _CODES.items()}
_MEANING = {
    Status.COMPLETED: "the whole duration was simulated",
    Status.DIVERGED: "the state or the input became non-finite or left the divergence bounds",
    Status.FAILED: "more mode switches within one sample than max_events_per_tick",
    Status.INVALID: "the variant's parameters were refused; it was not simulated",
}
#: the kernel's codes, for compiled code (plain ints)
COMPLETED_CODE, DIVERGED_CODE, FAILED_CODE = 0, 1, 2
#: labels indexed by kernel code (vectorised look-up of a batch's INFO column)
LABELS = tuple(s.value for s in sorted(_CODES, key=_CODES.get))
