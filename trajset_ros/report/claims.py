"""The paper's claims, each checked on a build: one function per claim.

A claim function reads a :class:`BuildRecords` and returns a :class:`Claim`: the statement,
where the paper makes it, the criterion, the verdict and the numbers behind it. Each claim is
a list of comparisons (:mod:`trajset_ros.report.verdicts`); those that read a degenerate set
(:mod:`trajset_ros.report.degenerate`) are left out and named, and a claim with nothing else
to go on is ``undecided (degenerate)``. :data:`CLAIM_CHECKS` lists them in report order; to
add a claim, write its function and append it there. References name the paper's tables and
the sections of its LaTeX (``sections/experiments.tex``, ``sections/resultsAndDiscussions.tex``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_INTERSECTION,
    CLUSTER_NON_INTERSECTION,
)
from trajset_ros.report.degenerate import is_degenerate
from trajset_ros.report.paper_tables import table1_removed_shares
from trajset_ros.report.records import (
    BuildRecords,
    MethodKey,
    SetRecord,
    dac_mean_of,
    dac_of,
    lb_of,
)
from trajset_ros.report.table_base import MISSING, Table, fmt, size_label
from trajset_ros.report.verdicts import (
    HELD,
    NOT_HELD,
    NOT_TESTED,
    UNDECIDED,
    Comparison,
    Decision,
    combine,
    decide,
    left_out_note,
)

__all__ = ["CLAIM_CHECKS", "HELD", "NOT_HELD", "NOT_TESTED", "UNDECIDED", "Claim", "claims"]

# The paper (Experiments, "Evaluation of sets on T_full"): the 0.2 m threshold reduces a
# Ran-Samp set "by approximately 15%" "as can be seen from Table 1". Table 1's own sizes
# (854 of 1k ... 4023 of 5k) give the range the claim uses.
PAPER_REMOVED_RANGE: Final[tuple[float, float]] = (
    min(table1_removed_shares()),
    max(table1_removed_shares()),
)
PAPER_REMOVED_MEAN: Final[float] = float(np.mean(table1_removed_shares()))
# A DAC "kept" (not lower) when it is no lower than the other by more than this many standard
# errors of the difference: the paper gives no tolerance (its ±2% is Ran-Samp's seed-to-seed
# variance, Experiments), so "kept" means not significantly lower on this build's own noise.
DAC_KEPT_SE: Final[float] = 2.0


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims checked on this data.

    Attributes:
        claim: the statement.
        reference: where the paper makes it (table, section of the paper's LaTeX, abstract).
        criterion: how the verdict is decided.
        verdict: ``held``, ``not held``, ``undecided (degenerate)`` or ``not tested``.
        numbers: the figures behind the verdict (on the comparisons kept).
        left_out: the comparisons left out for reading a degenerate set, and why ("" if none).
    """

    claim: str
    reference: str
    criterion: str
    verdict: str
    numbers: str
    left_out: str = ""


ClaimCheck = Callable[[BuildRecords], Claim]


def _mean(values: list[float], digits: int = 3) -> str:
    return fmt(float(np.mean(values)) if values else None, digits)


def _size_methods(b: BuildRecords) -> list[MethodKey]:
    """Methods whose sets have their nominal size (CoverNet's size is what eps gives)."""
    return [m for m in b.methods() if m[0] != "covernet"]


def _rids_tau(b: BuildRecords) -> float | None:
    """The paper's RIDS threshold, 0.2 m, if built; else the smallest tau built."""
    tau = b.tau_near(0.2)
    taus = b.taus()
    return tau if tau is not None else (taus[0] if taus else None)


def _pairs(
    b: BuildRecords, first: MethodKey, second: MethodKey
) -> Iterator[tuple[SetRecord, SetRecord]]:
    """The two methods' sets of the same cluster and nominal size, where both were built."""
    for c in b.clusters():
        for k in b.sizes():
            r1, r2 = b.get(c, first[0], k, first[1]), b.get(c, second[0], k, second[1])
            if r1 is not None and r2 is not None:
                yield r1, r2


def _lb_below(r1: SetRecord, r2: SetRecord, queries: str | None = None) -> Comparison | None:
    """LB.minADE(r1) < LB.minADE(r2) (both on ``queries``, default each one's own)."""
    x, y = lb_of(r1, queries), lb_of(r2, queries)
    return None if x is None or y is None else Comparison(x < y, (r1, r2), x - y)


def _dac_above(r1: SetRecord, r2: SetRecord, scenes: str | None = None) -> Comparison | None:
    """DAC(r1) > DAC(r2) (both on ``scenes``, default each one's own)."""
    x, y = dac_mean_of(r1, scenes), dac_mean_of(r2, scenes)
    return None if x is None or y is None else Comparison(x > y, (r1, r2), x - y)


def _dac_kept(r1: SetRecord, r2: SetRecord) -> Comparison | None:
    """DAC(r1) >= DAC(r2) - DAC_KEPT_SE * SE of the difference."""
    d1, d2 = dac_of(r1), dac_of(r2)
    if d1 is None or d2 is None:
        return None
    tol = DAC_KEPT_SE * math.hypot(d1[1], d2[1])
    return Comparison(d1[0] >= d2[0] - tol, (r1, r2), d1[0] - d2[0])


def _some(items: Iterable[Comparison | None]) -> list[Comparison]:
    return [c for c in items if c is not None]


def _claim(claim: str, reference: str, criterion: str, numbers: str, *parts: Decision) -> Claim:
    return Claim(claim, reference, criterion, combine(*parts), numbers, left_out_note(*parts))


def lb_falls_with_size(b: BuildRecords) -> Claim:
    """LB.minADE at the largest set size is lower than at the smallest."""
    comps: list[Comparison] = []
    mono: list[bool] = []
    examples: list[str] = []
    for c in b.clusters():
        for sampler, tau in _size_methods(b):
            series = [
                r
                for k in b.sizes()
                if (r := b.get(c, sampler, k, tau)) is not None and lb_of(r) is not None
            ]
            clean = [r for r in series if not is_degenerate(r)]
            # Decided on the non-degenerate sets; a series without two of them is left out.
            pts = clean if len(clean) >= 2 else series
            if len(pts) < 2:
                continue
            vals = [float(lb_of(r) or 0.0) for r in pts]
            sets = (pts[0], pts[-1]) if pts is clean else tuple(pts)
            comps.append(Comparison(vals[-1] < vals[0], sets, vals[-1] - vals[0]))
            if pts is clean:
                mono.append(all(y <= x for x, y in itertools.pairwise(vals)))
                if sampler in ("metric", "random") and c == CLUSTER_ALL:
                    examples.append(
                        f"{sampler}: {vals[0]:.3f} ({size_label(pts[0].requested_size)}) -> "
                        f"{vals[-1]:.3f} ({size_label(pts[-1].requested_size)})"
                    )
    d = decide(comps)
    return _claim(
        "LB.minADE falls with set size",
        "Tables 1 and 2; Experiments (both subsections)",
        "every (cluster, method) series of non-degenerate sets: LB.minADE at its largest size "
        "< at its smallest",
        f"largest < smallest size in {d.passed()} series (cluster x method); monotone in "
        f"{sum(mono)}/{len(mono)}; T_full " + ("; ".join(examples) or MISSING),
        d,
    )


def metric_beats_random_on_lb(b: BuildRecords) -> Claim:
    """Metric-driven sets have a lower LB.minADE than random sets."""
    d = decide(_some(_lb_below(r1, r2) for r1, r2 in _pairs(b, ("metric", None), ("random", None))))
    return _claim(
        "metric-driven beats random on LB.minADE",
        "Table 1; Experiments, Evaluation of sets on T_full",
        "every (cluster, size): LB.minADE(metric) < LB.minADE(random)",
        f"metric < random in {d.passed()} (cluster, size) pairs; mean difference "
        f"{_mean(d.values())} m",
        d,
    )


def random_beats_metric_on_dac(b: BuildRecords) -> Claim:
    """Random sets have a higher DAC than metric-driven sets."""
    d = decide(
        _some(_dac_above(r1, r2) for r1, r2 in _pairs(b, ("random", None), ("metric", None)))
    )
    return _claim(
        "random beats metric-driven on DAC",
        "Table 2 and Fig. comparison-md-rs; Experiments (both subsections)",
        "every (cluster, size): DAC(random) > DAC(metric)",
        f"random > metric in {d.passed()} (cluster, size) pairs; mean DAC difference "
        f"{_mean(d.values())}",
        d,
    )


def rids_beats_metric_on_dac(b: BuildRecords) -> Claim:
    """RIDS sets have a higher DAC than metric-driven sets (the abstract's main claim).

    Decided at the paper's RIDS threshold (0.2 m, the RIDS paragraph; else the smallest tau
    built); the other taus' counts are shown beside it.
    """
    tau_r = _rids_tau(b)
    by_tau: dict[float, Decision] = {}
    for tau in b.taus():
        pairs = _pairs(b, ("rids", tau), ("metric", None))
        by_tau[tau] = decide(_some(_dac_above(r1, r2) for r1, r2 in pairs))
    d = by_tau.get(tau_r) if tau_r is not None else None
    d = d if d is not None else decide([])
    others = "; ".join(
        f"at {t:g} m: {x.passed()}" for t, x in by_tau.items() if t != tau_r and x.kept
    )
    return _claim(
        f"RIDS ({fmt(tau_r, 1) if tau_r else MISSING} m) beats metric-driven sampling on DAC",
        'abstract ("outperforms metric-driven sampling in terms of trajectory '
        'admissibility"); Introduction, contributions; Results and Discussions',
        "every (cluster, size): DAC(RIDS) > DAC(metric), RIDS at the paper's 0.2 m",
        f"RIDS > metric in {d.passed()} (cluster, size) pairs; mean DAC difference "
        f"{_mean(d.values())}" + (f" (not judged, {others})" if others else ""),
        d,
    )


def threshold_thins_random_and_raises_dac(b: BuildRecords) -> Claim:
    """The 0.2 m threshold removes 14.6-19.5% of a T_full random set and does not lower DAC."""
    tau02 = b.tau_near(0.2)
    shares: list[Comparison] = []
    dacs: list[Comparison] = []
    lo, hi = PAPER_REMOVED_RANGE
    if tau02 is not None:
        for k in b.sizes():
            rt = b.get(CLUSTER_ALL, "random-threshold", k, tau02)
            rnd = b.get(CLUSTER_ALL, "random", k)
            if rt is None or rnd is None:
                continue
            shares.append(Comparison(True, (rt, rnd), 1.0 - rt.size / rnd.size))
            d_rt, d_rnd = dac_mean_of(rt), dac_mean_of(rnd)
            dacs.append(Comparison(d_rt is not None and d_rnd is not None and d_rt >= d_rnd, (rt,)))
    d_share, d_dac = decide(shares), decide(dacs)
    removed = d_share.values()
    if removed:
        mean_removed = float(np.mean(removed))
        in_range = lo <= mean_removed <= hi
        d_share = Decision(HELD if in_range else NOT_HELD, d_share.kept, d_share.left_out)
        numbers = (
            f"removed {mean_removed:.1%} on average (per size "
            f"{', '.join(f'{x:.1%}' for x in removed)}); DAC raised in {d_dac.passed()} sizes"
        )
    else:
        numbers = (
            "every random / random-threshold@0.2 pair from T_full is degenerate"
            if d_share.left_out
            else "no random and random-threshold@0.2 sets from T_full"
        )
    return _claim(
        f"the 0.2 m threshold removes {lo:.1%}-{hi:.1%} of a random set and raises DAC",
        "Table 1 (sizes after the threshold: mean "
        f"{PAPER_REMOVED_MEAN:.1%} removed); Experiments, Evaluation of sets on T_full",
        f"T_full sets: mean removed share within Table 1's range {lo:.1%}-{hi:.1%} and "
        "DAC(thresholded) >= DAC(random) at every size",
        numbers,
        d_share,
        d_dac,
    )


def _own_and_full(b: BuildRecords) -> Iterator[tuple[str, SetRecord, SetRecord]]:
    """(cluster, the cluster's set, the T_full set of the same method and size) where built."""
    for c in (CLUSTER_NON_INTERSECTION, CLUSTER_INTERSECTION):
        for sampler, tau in _size_methods(b):
            for k in b.sizes():
                own, full = b.get(c, sampler, k, tau), b.get(CLUSTER_ALL, sampler, k, tau)
                if own is not None and full is not None:
                    yield c, own, full


def scene_specific_beats_t_full(b: BuildRecords) -> Claim:
    """A cluster's set beats the T_full set of the same method and size on its queries."""
    d = decide(_some(_lb_below(own, full, c) for c, own, full in _own_and_full(b)))
    return _claim(
        "scene-specific sets beat sets from T_full on their own scenes",
        "Table 2 (LB. minADE w/ T_full); Experiments, Evaluation of scene-specific sets",
        "every (cluster, method, size): the cluster's set beats the T_full set of the "
        "same method and size on the cluster's queries",
        f"LB.minADE(scene-specific) < LB.minADE w/ T_full in {d.passed()} "
        f"(cluster, method, size) triples; mean difference {_mean(d.values())} m",
        d,
    )


def scene_specific_beats_t_full_on_dac(b: BuildRecords) -> Claim:
    """A cluster's set has a higher DAC on its scenes than the T_full set of the same kind."""
    d = decide(_some(_dac_above(own, full, c) for c, own, full in _own_and_full(b)))
    return _claim(
        "scene-specific sets beat sets from T_full on DAC",
        'abstract ("scene-specific sets achieve higher plausibility ... compared to '
        'traditional single-set approaches"); Results and Discussions',
        "every (cluster, method, size): DAC of the cluster's set > DAC of the T_full set of "
        "the same method and size, both on the cluster's DAC scenes",
        f"DAC(scene-specific) > DAC(T_full set) in {d.passed()} (cluster, method, size) "
        f"triples; mean difference {_mean(d.values())}",
        d,
    )


def rids_keeps_dac_with_lower_lb(b: BuildRecords) -> Claim:
    """RIDS has a lower LB.minADE than Ran-Samp and keeps its DAC (Table 2)."""
    tau_r = _rids_tau(b)
    pairs = list(_pairs(b, ("rids", tau_r), ("random", None))) if tau_r is not None else []
    d_lb = decide(_some(_lb_below(r1, r2) for r1, r2 in pairs))
    d_dac = decide(_some(_dac_kept(r1, r2) for r1, r2 in pairs))
    return _claim(
        f"RIDS ({fmt(tau_r, 1) if tau_r else MISSING} m) keeps Ran-Samp's DAC with a "
        "lower LB.minADE",
        "Table 2 (RIDS and Ran-Samp rows); Experiments, the RIDS paragraph; Results and "
        'Discussions ("RIDS; a variant of random sampling ... resulting in an improved DAC")',
        "every (cluster, size): LB.minADE(RIDS) < LB.minADE(Ran-Samp), and DAC(RIDS) >= "
        f"DAC(Ran-Samp) - {DAC_KEPT_SE:g} SE of the difference (the paper gives no tolerance)",
        f"LB.minADE(RIDS) < LB.minADE(Ran-Samp) in {d_lb.passed()}; DAC kept in "
        f"{d_dac.passed()} (cluster, size) pairs; mean DAC difference {_mean(d_dac.values())}",
        d_lb,
        d_dac,
    )


def _rids_vs_threshold(b: BuildRecords, tau: float, table: str) -> Claim:
    """RIDS at ``tau`` beats the thresholded set on LB.minADE and keeps its DAC."""
    t = b.tau_near(tau)
    pairs = list(_pairs(b, ("rids", t), ("random-threshold", t))) if t is not None else []
    d_lb = decide(_some(_lb_below(r1, r2) for r1, r2 in pairs))
    d_dac = decide(_some(_dac_kept(r1, r2) for r1, r2 in pairs))
    return _claim(
        f"RIDS ({tau:g} m) keeps the thresholded set's DAC with a lower LB.minADE",
        f"{table} (RIDS vs Thresholded Set's columns); Results and Discussions (\"these "
        'improved DAC values remain improved when performing the RIDS sampling process")',
        "every (cluster, size): LB.minADE(RIDS) < LB.minADE(Ran-Samp@"
        f"{tau:g}m), and DAC(RIDS) >= its DAC - {DAC_KEPT_SE:g} SE of the difference",
        f"lower LB.minADE in {d_lb.passed()}; DAC kept in {d_dac.passed()} (cluster, size) "
        f"pairs; mean LB difference {_mean(d_lb.values())} m, mean DAC difference "
        f"{_mean(d_dac.values())}",
        d_lb,
        d_dac,
    )


def rids_vs_threshold_05(b: BuildRecords) -> Claim:
    """RIDS vs the thresholded set at 0.5 m (Table 3)."""
    return _rids_vs_threshold(b, 0.5, "Table 3")


def rids_vs_threshold_02(b: BuildRecords) -> Claim:
    """RIDS vs the thresholded set at 0.2 m (Table 4)."""
    return _rids_vs_threshold(b, 0.2, "Table 4")


def intersection_scores_worse(b: BuildRecords) -> Claim:
    """Intersection sets have a higher LB.minADE and a lower DAC than non-intersection sets."""
    lbs: list[Comparison] = []
    dacs: list[Comparison] = []
    for sampler, tau in _size_methods(b):
        for k in b.sizes():
            ri = b.get(CLUSTER_INTERSECTION, sampler, k, tau)
            rn = b.get(CLUSTER_NON_INTERSECTION, sampler, k, tau)
            if ri is None or rn is None:
                continue
            lbs += _some([_lb_below(rn, ri)])
            dacs += _some([_dac_above(rn, ri)])
    d_lb, d_dac = decide(lbs), decide(dacs)
    # No DAC measured at all: decided on LB.minADE alone.
    parts = (d_lb, d_dac) if dacs else (d_lb,)
    return _claim(
        "intersection sets score worse than non-intersection sets",
        "Table 2; Experiments, Evaluation of scene-specific sets",
        "every (method, size): LB.minADE(M_1) > LB.minADE(M_0) and DAC(M_1) < DAC(M_0)",
        f"higher LB.minADE in {d_lb.passed()}, lower DAC in {d_dac.passed()} (method, size) pairs",
        *parts,
    )


# Report order.
CLAIM_CHECKS: Final[tuple[ClaimCheck, ...]] = (
    lb_falls_with_size,
    metric_beats_random_on_lb,
    random_beats_metric_on_dac,
    rids_beats_metric_on_dac,
    threshold_thins_random_and_raises_dac,
    scene_specific_beats_t_full,
    scene_specific_beats_t_full_on_dac,
    rids_keeps_dac_with_lower_lb,
    rids_vs_threshold_05,
    rids_vs_threshold_02,
    intersection_scores_worse,
)


def claims(b: BuildRecords) -> list[Claim]:
    """Check every claim of :data:`CLAIM_CHECKS` on the build."""
    return [check(b) for check in CLAIM_CHECKS]


def claims_table(cs: list[Claim]) -> Table:
    """The claims as a table."""
    header = ["Claim", "On this data", "Numbers", "Criterion", "Paper", "Left out (degenerate)"]
    rows = [
        [c.claim, f"**{c.verdict}**", c.numbers, c.criterion, c.reference, c.left_out or "—"]
        for c in cs
    ]
    crows: list[list[Any]] = [
        [c.claim, c.verdict, c.numbers, c.criterion, c.reference, c.left_out] for c in cs
    ]
    return Table("claims", "The paper's claims on this data", header, rows, header, crows)
