"""How a claim's verdict is decided from its comparisons: one noise rule, one minimum count.

A claim is a list of :class:`Comparison` (one per cluster, size, ... pair the claim checks),
each a margin signed so that a positive one favours the claim, with its standard error. One
noise rule for every claim: a margin within :data:`NOISE_SE` standard errors of zero is
**tied** (a "beats" comparison does not pass on a tie; a "kept" / "comparable" one does).
:func:`decide` then leaves out, on in-sample figures only, the displacement comparisons that
read a degenerate set (:mod:`trajset_ros.report.degenerate`; held-out figures and DAC are not
biased by K/N) and decides on the rest:

- ``not tested``: no comparison at all; ``undecided (degenerate)``: only left-out ones;
- ``too few to decide``: fewer than :data:`MIN_COMPARISONS` kept;
- ``not held``: one kept comparison fails beyond the noise;
- ``tied``: none fails, one is within the noise (a "beats" comparison);
- ``held``: every kept comparison passes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from trajset_ros.report.degenerate import degenerate_reason
from trajset_ros.report.records import IN_SAMPLE, SetRecord, Split

HELD: Final[str] = "held"
NOT_HELD: Final[str] = "not held"
TIED: Final[str] = "tied"
TOO_FEW: Final[str] = "too few to decide"
NOT_TESTED: Final[str] = "not tested"
UNDECIDED: Final[str] = "undecided (degenerate)"
# A margin within this many standard errors of zero is a tie (the one noise rule).
NOISE_SE: Final[float] = 2.0
# A claim decided on fewer kept comparisons than this reads "too few to decide".
MIN_COMPARISONS: Final[int] = 4

PASS: Final[str] = "pass"
TIE: Final[str] = "tie"
FAIL: Final[str] = "fail"


@dataclass(frozen=True)
class Comparison:
    """One check of a claim on a few sets.

    Attributes:
        margin: the figure the check is decided on, positive in the claim's favour (e.g.
            LB.minADE(random) - LB.minADE(metric) for "metric beats random").
        se: the margin's standard error (None: not recorded, an older build: no tie band).
        sets: the sets it reads.
        value: the figure shown in the claim's numbers (default: the margin).
        reads_lb: whether it reads in-sample displacement figures (only those are left out
            for a degenerate set).
        ties_pass: a "kept" / "comparable" check: a tie passes.
    """

    margin: float
    se: float | None
    sets: tuple[SetRecord, ...]
    value: float | None = None
    reads_lb: bool = True
    ties_pass: bool = False

    @property
    def outcome(self) -> str:
        """:data:`PASS`, :data:`TIE` or :data:`FAIL` under the noise rule."""
        band = NOISE_SE * (self.se or 0.0)
        if self.margin > band:
            return PASS
        if self.margin < -band:
            return FAIL
        return PASS if self.ties_pass else TIE

    @property
    def ok(self) -> bool:
        """Whether the check passes."""
        return self.outcome == PASS

    @property
    def shown(self) -> float:
        """The figure shown in the claim's numbers."""
        return self.margin if self.value is None else self.value

    @property
    def degenerate(self) -> tuple[SetRecord, ...]:
        """Its degenerate sets."""
        return tuple(s for s in self.sets if degenerate_reason(s) is not None)


@dataclass(frozen=True)
class Decision:
    """The verdict of one part of a claim.

    Attributes:
        verdict: one of the module's verdicts.
        kept: the comparisons the verdict was decided on.
        left_out: the comparisons left out (in-sample displacement figures of a degenerate set).
    """

    verdict: str
    kept: tuple[Comparison, ...]
    left_out: tuple[Comparison, ...]

    def passed(self) -> str:
        """``passed/kept``, with the ties and failures: ``5/8 (2 tied, 1 failed)``."""
        ties = sum(c.outcome == TIE for c in self.kept)
        fails = sum(c.outcome == FAIL for c in self.kept)
        extra = ", ".join(
            t for t in (f"{ties} tied" if ties else "", f"{fails} failed" if fails else "") if t
        )
        return f"{sum(c.ok for c in self.kept)}/{len(self.kept)}" + (f" ({extra})" if extra else "")

    def values(self) -> list[float]:
        """The kept comparisons' shown figures."""
        return [c.shown for c in self.kept]


def verdict_of(kept: Sequence[Comparison], left_out: int = 0) -> str:
    """The verdict of the kept comparisons (module docstring), ``left_out`` others left out."""
    if not kept:
        return UNDECIDED if left_out else NOT_TESTED
    if len(kept) < MIN_COMPARISONS:
        return TOO_FEW
    outcomes = {c.outcome for c in kept}
    return NOT_HELD if FAIL in outcomes else TIED if TIE in outcomes else HELD


def decide(comparisons: Sequence[Comparison], split: Split = IN_SAMPLE) -> Decision:
    """The verdict of a list of comparisons on a split (module docstring).

    Args:
        comparisons: the claim's checks.
        split: the queries its displacement figures were read on; on :data:`IN_SAMPLE` the
            displacement comparisons with a degenerate set are left out.

    Returns:
        The decision.
    """

    def out(c: Comparison) -> bool:
        return split == IN_SAMPLE and c.reads_lb and bool(c.degenerate)

    kept = tuple(c for c in comparisons if not out(c))
    left = tuple(c for c in comparisons if out(c))
    return Decision(verdict_of(kept, len(left)), kept, left)


# combine: the first of these a part has is the claim's verdict.
_PRECEDENCE: Final[tuple[str, ...]] = (NOT_HELD, UNDECIDED, TOO_FEW, NOT_TESTED, TIED)


def combine(*parts: Decision) -> str:
    """The verdict of a claim with several parts, each required.

    ``not held`` if a part is not held; else undecided, too few, not tested, tied (in that
    order) if a part is; else ``held``.
    """
    verdicts = [p.verdict for p in parts]
    return next((v for v in _PRECEDENCE if v in verdicts), HELD)


def left_out_note(*parts: Decision) -> str:
    """Why comparisons were left out: their count, how many would fail, the first reason."""
    left = [c for p in parts for c in p.left_out]
    if not left:
        return ""
    failing = sum(c.outcome == FAIL for c in left)
    first = left[0].degenerate[0]
    reason = degenerate_reason(first)
    return (
        f"{len(left)} comparison(s) with degenerate sets left out ({failing} would fail); "
        f"e.g. {first.name}: {reason}"
    )
