"""The paper's claims, each checked on a build: one function per claim.

A claim function reads a :class:`BuildRecords` and returns a :class:`Claim`: the statement,
where the paper makes it, the criterion, the verdict (``held`` / ``not held`` / ``not tested``
when the build lacks the sets it needs) and the numbers behind it. :data:`CLAIM_CHECKS` lists
them in report order; to add a claim, write its function and append it there.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_INTERSECTION,
    CLUSTER_NON_INTERSECTION,
)
from trajset_ros.report.records import (
    BuildRecords,
    MethodKey,
    SetRecord,
    dac_mean_of,
    dac_of,
    lb_of,
)
from trajset_ros.report.tables import MISSING, Table, fmt

HELD: Final[str] = "held"
NOT_HELD: Final[str] = "not held"
NOT_TESTED: Final[str] = "not tested"

# The paper (sections/experiments.tex, "Evaluation of sets on T_full"): the 0.2 m threshold
# reduces a Ran-Samp set "by approximately 15%" "as can be seen from Table 1". Table 1's own
# sizes (854 of 1k ... 4023 of 5k) give 14.6% to 19.5%, 17.7% on average.
PAPER_REMOVED_SHARE: Final[float] = 0.15
# Not in the paper ("approximately"): our band around PAPER_REMOVED_SHARE; it holds all of
# Table 1's per-size shares (14.6% to 19.5%).
REMOVED_SHARE_TOLERANCE: Final[float] = 0.05
# The paper (sections/experiments.tex, "Evaluation of sets on T_full"): Ran-Samp "exhibits a
# variance of ±2%"; RIDS keeps Ran-Samp's DAC when it is no lower by more than that (or 2 SE).
RIDS_DAC_TOLERANCE: Final[float] = 0.02


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims checked on this data.

    Attributes:
        claim: the statement.
        reference: where the paper makes it (table, section of the paper's LaTeX, abstract).
        criterion: how the verdict is decided.
        verdict: :data:`HELD`, :data:`NOT_HELD` or :data:`NOT_TESTED`.
        numbers: the figures behind the verdict.
    """

    claim: str
    reference: str
    criterion: str
    verdict: str
    numbers: str


ClaimCheck = Callable[[BuildRecords], Claim]


def _verdict(tested: bool, held: bool) -> str:
    if not tested:
        return NOT_TESTED
    return HELD if held else NOT_HELD


def _frac(flags: list[bool]) -> str:
    return f"{sum(flags)}/{len(flags)}"


def _mean(diffs: list[float]) -> str:
    return fmt(float(np.mean(diffs)) if diffs else None)


def _size_methods(b: BuildRecords) -> list[MethodKey]:
    """Methods whose sets have their nominal size (CoverNet's size is what eps gives)."""
    return [m for m in b.methods() if m[0] != "covernet"]


def _pairs(
    b: BuildRecords, first: MethodKey, second: MethodKey
) -> Iterator[tuple[SetRecord, SetRecord]]:
    """The two methods' sets of the same cluster and nominal size, where both were built."""
    for c in b.clusters():
        for k in b.sizes():
            r1, r2 = b.get(c, first[0], k, first[1]), b.get(c, second[0], k, second[1])
            if r1 is not None and r2 is not None:
                yield r1, r2


def lb_falls_with_size(b: BuildRecords) -> Claim:
    """LB.minADE at the largest set size is lower than at the smallest."""
    flags: list[bool] = []
    mono: list[bool] = []
    examples: list[str] = []
    for c in b.clusters():
        for sampler, tau in _size_methods(b):
            vals = [lb_of(b.get(c, sampler, k, tau)) for k in b.sizes()]
            series = [v for v in vals if v is not None]
            if len(series) < 2:
                continue
            flags.append(series[-1] < series[0])
            mono.append(all(y <= x for x, y in itertools.pairwise(series)))
            if sampler in ("metric", "random") and c == CLUSTER_ALL:
                examples.append(f"{sampler}: {series[0]:.3f} -> {series[-1]:.3f}")
    return Claim(
        claim="LB.minADE falls with set size",
        reference="Tables 1 and 2; Experiments (both subsections)",
        criterion="every (cluster, method) series: LB.minADE at the largest size < at the smallest",
        verdict=_verdict(bool(flags), all(flags)),
        numbers=f"largest < smallest size in {_frac(flags)} series (cluster x method); "
        f"monotone in {_frac(mono)}; T_full " + ("; ".join(examples) or MISSING),
    )


def _differences(
    b: BuildRecords,
    first: MethodKey,
    second: MethodKey,
    value: Callable[[SetRecord], float | None],
) -> list[float]:
    """``value(first's set) - value(second's set)`` per (cluster, size) where both have one."""
    out: list[float] = []
    for r1, r2 in _pairs(b, first, second):
        x, y = value(r1), value(r2)
        if x is not None and y is not None:
            out.append(x - y)
    return out


def metric_beats_random_on_lb(b: BuildRecords) -> Claim:
    """Metric-driven sets have a lower LB.minADE than random sets."""
    diffs = _differences(b, ("metric", None), ("random", None), lb_of)
    flags = [d < 0.0 for d in diffs]
    return Claim(
        claim="metric-driven beats random on LB.minADE",
        reference="Table 1; Experiments, Evaluation of sets on T_full",
        criterion="every (cluster, size): LB.minADE(metric) < LB.minADE(random)",
        verdict=_verdict(bool(flags), all(flags)),
        numbers=f"metric < random in {_frac(flags)} (cluster, size) pairs; "
        f"mean difference {_mean(diffs)} m",
    )


def random_beats_metric_on_dac(b: BuildRecords) -> Claim:
    """Random sets have a higher DAC than metric-driven sets."""
    diffs = _differences(b, ("random", None), ("metric", None), dac_mean_of)
    flags = [d > 0.0 for d in diffs]
    return Claim(
        claim="random beats metric-driven on DAC",
        reference="Table 2 and Fig. comparison-md-rs; Experiments (both subsections)",
        criterion="every (cluster, size): DAC(random) > DAC(metric)",
        verdict=_verdict(bool(flags), all(flags)),
        numbers=f"random > metric in {_frac(flags)} (cluster, size) pairs; "
        f"mean DAC difference {_mean(diffs)}",
    )


def threshold_thins_random_and_raises_dac(b: BuildRecords) -> Claim:
    """The 0.2 m threshold removes about 15% of a T_full random set and does not lower DAC."""
    tau02 = b.tau_near(0.2)
    removed: list[float] = []
    flags: list[bool] = []
    if tau02 is not None:
        for k in b.sizes():
            rt = b.get(CLUSTER_ALL, "random-threshold", k, tau02)
            rnd = b.get(CLUSTER_ALL, "random", k)
            if rt is None or rnd is None:
                continue
            removed.append(1.0 - rt.size / rnd.size)
            d_rt, d_rnd = dac_of(rt), dac_of(rnd)
            if d_rt is not None and d_rnd is not None:
                flags.append(d_rt[0] >= d_rnd[0])
    if removed:
        mean_removed = float(np.mean(removed))
        share_ok = abs(mean_removed - PAPER_REMOVED_SHARE) <= REMOVED_SHARE_TOLERANCE
        verdict = _verdict(True, share_ok and bool(flags) and all(flags))
        numbers = (
            f"removed {mean_removed:.1%} on average (per size "
            f"{', '.join(f'{x:.1%}' for x in removed)}); DAC raised in {_frac(flags)} sizes"
        )
    else:
        verdict, numbers = NOT_TESTED, "no random and random-threshold@0.2 sets from T_full"
    return Claim(
        claim="the 0.2 m threshold removes about 15% of a random set and raises DAC",
        reference="Table 1; Experiments, Evaluation of sets on T_full",
        criterion=f"T_full sets: mean removed share within {PAPER_REMOVED_SHARE:.0%} ± "
        f"{REMOVED_SHARE_TOLERANCE:.0%} and DAC(thresholded) >= DAC(random) at every size",
        verdict=verdict,
        numbers=numbers,
    )


def scene_specific_beats_t_full(b: BuildRecords) -> Claim:
    """A cluster's set beats the T_full set of the same method and size on its queries."""
    flags: list[bool] = []
    diffs: list[float] = []
    for c in (CLUSTER_NON_INTERSECTION, CLUSTER_INTERSECTION):
        for sampler, tau in _size_methods(b):
            for k in b.sizes():
                own = lb_of(b.get(c, sampler, k, tau))
                full = lb_of(b.get(CLUSTER_ALL, sampler, k, tau), c)
                if own is not None and full is not None:
                    flags.append(own < full)
                    diffs.append(own - full)
    return Claim(
        claim="scene-specific sets beat sets from T_full on their own scenes",
        reference="Table 2 (LB. minADE w/ T_full); Experiments, Evaluation of scene-specific sets",
        criterion="every (cluster, method, size): the cluster's set beats the T_full set of the "
        "same method and size on the cluster's queries",
        verdict=_verdict(bool(flags), all(flags)),
        numbers=f"LB.minADE(scene-specific) < LB.minADE w/ T_full in {_frac(flags)} "
        f"(cluster, method, size) triples; mean difference {_mean(diffs)} m",
    )


def rids_keeps_dac_with_lower_lb(b: BuildRecords) -> Claim:
    """RIDS has a lower LB.minADE than Ran-Samp and keeps its DAC (within a tolerance)."""
    taus = b.taus()
    tau_r = b.tau_near(0.2)
    if tau_r is None:
        tau_r = taus[0] if taus else None
    lb_flags: list[bool] = []
    dac_flags: list[bool] = []
    for rids, rnd in _pairs(b, ("rids", tau_r), ("random", None)):
        lr, ln = lb_of(rids), lb_of(rnd)
        dr, dn = dac_of(rids), dac_of(rnd)
        if lr is not None and ln is not None:
            lb_flags.append(lr < ln)
        if dr is not None and dn is not None:
            tol = max(RIDS_DAC_TOLERANCE, 2.0 * math.hypot(dr[1], dn[1]))
            dac_flags.append(dr[0] >= dn[0] - tol)
    return Claim(
        claim=f"RIDS ({fmt(tau_r, 1) if tau_r else MISSING} m) keeps Ran-Samp's DAC with a "
        "lower LB.minADE",
        reference="Tables 3 and 4; Results and Discussions; abstract",
        criterion="every (cluster, size): lower LB.minADE, and DAC(RIDS) >= DAC(Ran-Samp) - "
        f"max({RIDS_DAC_TOLERANCE}, 2 SE)",
        verdict=_verdict(bool(lb_flags and dac_flags), all(lb_flags) and all(dac_flags)),
        numbers=f"LB.minADE(RIDS) < LB.minADE(Ran-Samp) in {_frac(lb_flags)}; DAC kept in "
        f"{_frac(dac_flags)} (cluster, size) pairs",
    )


def intersection_scores_worse(b: BuildRecords) -> Claim:
    """Intersection sets have a higher LB.minADE and a lower DAC than non-intersection sets."""
    lb_flags: list[bool] = []
    dac_flags: list[bool] = []
    for sampler, tau in _size_methods(b):
        for k in b.sizes():
            ri = b.get(CLUSTER_INTERSECTION, sampler, k, tau)
            rn = b.get(CLUSTER_NON_INTERSECTION, sampler, k, tau)
            li, ln = lb_of(ri), lb_of(rn)
            di, dn = dac_of(ri), dac_of(rn)
            if li is not None and ln is not None:
                lb_flags.append(li > ln)
            if di is not None and dn is not None:
                dac_flags.append(di[0] < dn[0])
    return Claim(
        claim="intersection sets score worse than non-intersection sets",
        reference="Table 2; Experiments, Evaluation of scene-specific sets",
        criterion="every (method, size): LB.minADE(M_1) > LB.minADE(M_0) and DAC(M_1) < DAC(M_0)",
        verdict=_verdict(bool(lb_flags), all(lb_flags) and all(dac_flags)),
        numbers=f"higher LB.minADE in {_frac(lb_flags)}, lower DAC in {_frac(dac_flags)} "
        "(method, size) pairs",
    )


# Report order.
CLAIM_CHECKS: Final[tuple[ClaimCheck, ...]] = (
    lb_falls_with_size,
    metric_beats_random_on_lb,
    random_beats_metric_on_dac,
    threshold_thins_random_and_raises_dac,
    scene_specific_beats_t_full,
    rids_keeps_dac_with_lower_lb,
    intersection_scores_worse,
)


def claims(b: BuildRecords) -> list[Claim]:
    """Check every claim of :data:`CLAIM_CHECKS` on the build."""
    return [check(b) for check in CLAIM_CHECKS]


def claims_table(cs: list[Claim]) -> Table:
    """The claims as a table."""
    header = ["Claim", "On this data", "Numbers", "Criterion"]
    rows = [[c.claim, f"**{c.verdict}**", c.numbers, c.criterion] for c in cs]
    crows: list[list[Any]] = [[c.claim, c.verdict, c.numbers, c.criterion] for c in cs]
    return Table("claims", "The paper's claims on this data", header, rows, header, crows)
