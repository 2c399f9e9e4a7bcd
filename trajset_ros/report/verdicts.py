"""How a claim's verdict is decided from its comparisons, degenerate sets left out.

A claim is a list of :class:`Comparison` (one per cluster, size, ... pair the claim checks).
:func:`decide` leaves out the comparisons that involve a degenerate set
(:mod:`trajset_ros.report.degenerate`) and decides on the rest: ``held`` when each passes,
``not held`` when one fails, ``undecided (degenerate)`` when only degenerate comparisons were
left, ``not tested`` when there were none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from trajset_ros.report.degenerate import degenerate_reason
from trajset_ros.report.records import SetRecord

HELD: Final[str] = "held"
NOT_HELD: Final[str] = "not held"
NOT_TESTED: Final[str] = "not tested"
UNDECIDED: Final[str] = "undecided (degenerate)"


@dataclass(frozen=True)
class Comparison:
    """One check of a claim on a few sets.

    Attributes:
        ok: whether the check passes.
        sets: the sets it reads (a degenerate one takes the comparison out of the verdict).
        value: the figure behind it (a difference, a share), for the claim's numbers.
    """

    ok: bool
    sets: tuple[SetRecord, ...]
    value: float | None = None

    @property
    def degenerate(self) -> tuple[SetRecord, ...]:
        """Its degenerate sets."""
        return tuple(s for s in self.sets if degenerate_reason(s) is not None)


@dataclass(frozen=True)
class Decision:
    """The verdict of one part of a claim.

    Attributes:
        verdict: :data:`HELD`, :data:`NOT_HELD`, :data:`UNDECIDED` or :data:`NOT_TESTED`.
        kept: the comparisons the verdict was decided on (no degenerate set).
        left_out: the comparisons left out (a degenerate set in each).
    """

    verdict: str
    kept: tuple[Comparison, ...]
    left_out: tuple[Comparison, ...]

    def passed(self) -> str:
        """``passed/kept`` of the kept comparisons."""
        return f"{sum(c.ok for c in self.kept)}/{len(self.kept)}"

    def values(self) -> list[float]:
        """The kept comparisons' values."""
        return [c.value for c in self.kept if c.value is not None]


def decide(comparisons: Sequence[Comparison]) -> Decision:
    """The verdict of a list of comparisons, degenerate ones left out (module docstring)."""
    kept = tuple(c for c in comparisons if not c.degenerate)
    left = tuple(c for c in comparisons if c.degenerate)
    if kept:
        verdict = HELD if all(c.ok for c in kept) else NOT_HELD
    else:
        verdict = UNDECIDED if left else NOT_TESTED
    return Decision(verdict, kept, left)


def combine(*parts: Decision) -> str:
    """The verdict of a claim with several parts, each required.

    ``not held`` if a part is not held; else ``undecided`` if a part is undecided; else
    ``not tested`` if a part is untested; else ``held``.
    """
    verdicts = [p.verdict for p in parts]
    for v in (NOT_HELD, UNDECIDED, NOT_TESTED):
        if v in verdicts:
            return v
    return HELD


def left_out_note(*parts: Decision) -> str:
    """Why comparisons were left out: their count, how many would fail, the first reason."""
    left = [c for p in parts for c in p.left_out]
    if not left:
        return ""
    failing = sum(not c.ok for c in left)
    first = left[0].degenerate[0]
    reason = degenerate_reason(first)
    return (
        f"{len(left)} comparison(s) with degenerate sets left out ({failing} would fail); "
        f"e.g. {first.name}: {reason}"
    )
