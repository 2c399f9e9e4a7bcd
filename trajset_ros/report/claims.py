"""The paper's claims, each checked on a build: one function per claim, on one split.

A claim function reads a :class:`BuildRecords` and a :class:`Split` and returns a
:class:`Claim`: the statement as the paper makes it, where, the criterion, the verdict and the
numbers behind it. Each claim is a list of comparisons decided by the one noise rule of
:mod:`trajset_ros.report.verdicts` (within 2 SE: tied; fewer than 4 comparisons: too few to
decide). :func:`claims` checks each claim on the held-out split where the build kept one (the
verdict) and on the in-sample figures (the paper's, shown beside it), and flags a claim whose
two verdicts differ. A weaker reading of a sentence is its own claim, named as such.
:data:`CLAIM_CHECKS` lists them in report order; to add a claim, write its function and
append it there. References name the paper's tables and sections; only live text is quoted
(the LaTeX's ``%`` lines, such as the first abstract, are not the paper's claims).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from typing import Any, Final

import numpy as np

from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_INTERSECTION,
    CLUSTER_NON_INTERSECTION,
)
from trajset_ros.report.degenerate import is_degenerate
from trajset_ros.report.published_tables import table1_removed_shares
from trajset_ros.report.records import (
    HELD_OUT,
    IN_SAMPLE,
    BuildRecords,
    MethodKey,
    SetRecord,
    Split,
    dac_mean_of,
    dac_of,
    lb_of,
)
from trajset_ros.report.table_base import MISSING, Table, fmt, size_label
from trajset_ros.report.verdicts import (
    HELD,
    MIN_COMPARISONS,
    NOISE_SE,
    NOT_HELD,
    NOT_TESTED,
    PASS,
    TIED,
    TOO_FEW,
    UNDECIDED,
    Comparison,
    Decision,
    combine,
    decide,
    left_out_note,
    verdict_of,
)
from trajset_ros.sets.registry import SPECS_BY_NAME

__all__ = [
    "CLAIM_CHECKS",
    "HELD",
    "NOT_HELD",
    "NOT_TESTED",
    "TIED",
    "TOO_FEW",
    "UNDECIDED",
    "Claim",
    "ClaimResult",
    "claims",
]

# The paper (Experiments, "Evaluation of sets on T_full"): the 0.2 m threshold reduces a
# Ran-Samp set "by approximately 15%" "as can be seen from Table 1". Table 1's own sizes
# (854 of 1k ... 4023 of 5k) give the range the claim uses.
PAPER_REMOVED_RANGE: Final[tuple[float, float]] = (
    min(table1_removed_shares()),
    max(table1_removed_shares()),
)
PAPER_REMOVED_MEAN: Final[float] = float(np.mean(table1_removed_shares()))
# The abstract's "up to a 10% improvement in DAC", read as a relative gain over the baseline.
ABSTRACT_DAC_GAIN: Final[float] = 0.10
# The paper's two methods of Tables 1-2 ("both methods (metric-driven and Ran-Samp)").
BOTH_METHODS: Final[tuple[MethodKey, MethodKey]] = (("metric", None), ("random", None))
SCENE_CLUSTERS: Final[tuple[str, str]] = (CLUSTER_NON_INTERSECTION, CLUSTER_INTERSECTION)


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims checked on one split of this data.

    Attributes:
        claim: the statement.
        reference: where the paper makes it (table, section, quoted live text).
        criterion: how the verdict is decided.
        verdict: one of :mod:`trajset_ros.report.verdicts`' verdicts.
        numbers: the figures behind the verdict (on the comparisons kept).
        left_out: the comparisons left out for reading a degenerate set, and why ("" if none).
        split: the split its displacement figures were read on (``in-sample``, ``held-out``).
    """

    claim: str
    reference: str
    criterion: str
    verdict: str
    numbers: str
    left_out: str = ""
    split: str = IN_SAMPLE.name


@dataclass(frozen=True)
class ClaimResult:
    """A claim on the held-out split (where the build kept one) and in sample.

    Attributes:
        in_sample: the claim on the in-sample figures (the paper's).
        held_out: the claim on the held-out figures (None: the build kept no split).
    """

    in_sample: Claim
    held_out: Claim | None = None

    @property
    def decided(self) -> Claim:
        """The claim as decided: on held-out figures where there are some."""
        return self.held_out if self.held_out is not None else self.in_sample

    @property
    def differs(self) -> bool:
        """Whether the held-out and in-sample verdicts differ."""
        return self.held_out is not None and self.held_out.verdict != self.in_sample.verdict


ClaimCheck = Callable[[BuildRecords, Split], Claim]


def _mean(values: list[float], digits: int = 3) -> str:
    return fmt(float(np.mean(values)) if values else None, digits)


def _size_methods(b: BuildRecords) -> list[MethodKey]:
    """The paper's methods whose sets have their nominal size.

    CoverNet's size is what eps gives; the peer methods (``kmeans``) are not in the paper's
    claims (Tables 1-2 show them beside the paper's rows).
    """
    return [m for m in b.methods() if m[0] != "covernet" and not _is_peer(m[0])]


def _is_peer(sampler: str) -> bool:
    spec = SPECS_BY_NAME.get(sampler)
    return spec is not None and not spec.paper


def _rids_tau(b: BuildRecords) -> float | None:
    """The paper's RIDS threshold, 0.2 m, if built; else the smallest tau built."""
    tau = b.tau_near(0.2)
    taus = b.taus()
    return tau if tau is not None else (taus[0] if taus else None)


def _pairs(
    b: BuildRecords,
    first: MethodKey,
    second: MethodKey,
    clusters: Iterable[str] | None = None,
) -> Iterator[tuple[SetRecord, SetRecord]]:
    """The two methods' sets of the same cluster and nominal size, where both were built."""
    for c in b.clusters() if clusters is None else clusters:
        for k in b.sizes():
            r1, r2 = b.get(c, first[0], k, first[1]), b.get(c, second[0], k, second[1])
            if r1 is not None and r2 is not None:
                yield r1, r2


def _lb_se(r1: SetRecord, r2: SetRecord, queries: str | None, split: Split) -> float | None:
    """SE of LB(r1) - LB(r2), the two SEs combined as if independent.

    Conservative: both are read on the same queries, whose errors correlate positively.
    """
    key = "lb_min_ade_se"
    s1, s2 = lb_of(r1, queries, key, split), lb_of(r2, queries, key, split)
    return None if s1 is None or s2 is None else math.hypot(s1, s2)


def _lb_below(
    r1: SetRecord,
    r2: SetRecord,
    split: Split,
    queries: str | None = None,
    *,
    ties_pass: bool = False,
) -> Comparison | None:
    """LB.minADE(r1) < LB.minADE(r2) on ``split`` (both on ``queries``, default each one's own).

    With ``ties_pass``: "comparable" (not higher beyond the noise).
    """
    x, y = lb_of(r1, queries, split=split), lb_of(r2, queries, split=split)
    if x is None or y is None:
        return None
    return Comparison(y - x, _lb_se(r1, r2, queries, split), (r1, r2), x - y, ties_pass=ties_pass)


def _dac_above(
    r1: SetRecord, r2: SetRecord, scenes: str | None = None, *, ties_pass: bool = False
) -> Comparison | None:
    """DAC(r1) > DAC(r2) (both on ``scenes``, default each one's own); ``ties_pass``: kept."""
    d1, d2 = dac_of(r1, scenes), dac_of(r2, scenes)
    if d1 is None or d2 is None:
        return None
    diff = d1[0] - d2[0]
    se = math.hypot(d1[1], d2[1])
    return Comparison(diff, se, (r1, r2), reads_lb=False, ties_pass=ties_pass)


def _some(items: Iterable[Comparison | None]) -> list[Comparison]:
    return [c for c in items if c is not None]


def _claim(
    split: Split, claim: str, reference: str, criterion: str, numbers: str, *parts: Decision
) -> Claim:
    return Claim(
        claim,
        reference,
        criterion,
        combine(*parts),
        numbers,
        left_out_note(*parts),
        split.name,
    )


def lb_falls_with_size(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """LB.minADE decreases at every size step, for both methods and every cluster."""
    comps: list[Comparison] = []
    examples: list[str] = []
    for c in b.clusters():
        for sampler, tau in BOTH_METHODS:
            series = [
                r
                for k in b.sizes()
                if (r := b.get(c, sampler, k, tau)) is not None
                and lb_of(r, split=split) is not None
            ]
            comps += _some(_lb_below(r2, r1, split) for r1, r2 in itertools.pairwise(series))
            if c == CLUSTER_ALL and len(series) >= 2:
                a, z = series[0], series[-1]
                examples.append(
                    f"{sampler}: {fmt(lb_of(a, split=split))} ({size_label(a.requested_size)}) "
                    f"-> {fmt(lb_of(z, split=split))} ({size_label(z.requested_size)})"
                )
    d = decide(comps, split)
    return _claim(
        split,
        "LB.minADE decreases consistently with set size, for both methods and both scene types",
        'Experiments: "As the set size increases, the LB of the metrics linearly decreases" '
        '(Table 1); "the LB.minADE shows a consistent decrease for both methods (metric-driven '
        'and Ran-Samp) and across both scenario types" (Table 2)',
        "every size step of every (cluster, metric / Ran-Samp) series: LB.minADE at the larger "
        f"size < at the smaller, beyond {NOISE_SE:g} SE",
        f"lower at the next size in {d.passed()} steps (cluster x method x step); T_full "
        + ("; ".join(examples) or MISSING),
        d,
    )


def lb_lower_at_largest_size(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """Weaker variant: LB.minADE at the largest size is lower than at the smallest."""
    comps: list[Comparison] = []
    for c in b.clusters():
        for sampler, tau in _size_methods(b):
            series = [
                r
                for k in b.sizes()
                if (r := b.get(c, sampler, k, tau)) is not None
                and lb_of(r, split=split) is not None
            ]
            clean = [r for r in series if not is_degenerate(r)]
            # In sample: the ends of the non-degenerate sets where there are two.
            pts = clean if split == IN_SAMPLE and len(clean) >= 2 else series
            if len(pts) >= 2:
                comps += _some([_lb_below(pts[-1], pts[0], split)])
    d = decide(comps, split)
    return _claim(
        split,
        "(weaker variant) LB.minADE is lower at the largest set size than at the smallest",
        "the ends only of the paper's consistent decrease (Tables 1 and 2)",
        "every (cluster, method) series: LB.minADE at its largest size < at its smallest, "
        f"beyond {NOISE_SE:g} SE (in sample: the non-degenerate sets' ends)",
        f"largest < smallest in {d.passed()} series (cluster x method); mean difference "
        f"{_mean(d.values())} m",
        d,
    )


def metric_beats_random_on_lb(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """Metric-driven sets have a lower LB.minADE than random sets."""
    pairs = _pairs(b, ("metric", None), ("random", None))
    d = decide(_some(_lb_below(r1, r2, split) for r1, r2 in pairs), split)
    return _claim(
        split,
        "metric-driven sets beat Ran-Samp on LB.minADE",
        'Table 1; Experiments: "Sets generated through the metric-driven method perform well '
        'as expected ... when compared with Ran-Samp"',
        f"every (cluster, size): LB.minADE(metric) < LB.minADE(Ran-Samp), beyond {NOISE_SE:g} SE",
        f"metric < Ran-Samp in {d.passed()} (cluster, size) pairs; mean difference "
        f"{_mean(d.values())} m",
        d,
    )


def random_beats_metric_on_dac(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """Random sets have a higher DAC than metric-driven sets."""
    pairs = _pairs(b, ("random", None), ("metric", None))
    d = decide(_some(_dac_above(r1, r2) for r1, r2 in pairs), split)
    return _claim(
        split,
        "Ran-Samp shows higher DAC than metric-driven sets",
        'Table 2, Fig. comparison-md-rs; Experiments: "The Ran-Samp method consistently shows '
        'higher DAC values compared to metric-driven"',
        f"every (cluster, size): DAC(Ran-Samp) > DAC(metric), beyond {NOISE_SE:g} SE",
        f"Ran-Samp > metric in {d.passed()} (cluster, size) pairs; mean DAC difference "
        f"{_mean(d.values())}",
        d,
    )


def _rids_metric(b: BuildRecords, split: Split) -> tuple[float | None, Decision, Decision, str]:
    """RIDS (0.2 m) vs metric: the DAC decision, the comparable-LB decision, other taus."""
    tau_r = _rids_tau(b)
    by_tau: dict[float, Decision] = {}
    for tau in b.taus():
        at_tau = _pairs(b, ("rids", tau), ("metric", None))
        by_tau[tau] = decide(_some(_dac_above(r1, r2) for r1, r2 in at_tau), split)
    d = by_tau.get(tau_r) if tau_r is not None else None
    pairs = list(_pairs(b, ("rids", tau_r), ("metric", None))) if tau_r is not None else []
    d_lb = decide(_some(_lb_below(r1, r2, split, ties_pass=True) for r1, r2 in pairs), split)
    others = "; ".join(
        f"at {t:g} m: {x.passed()}" for t, x in by_tau.items() if t != tau_r and x.kept
    )
    return tau_r, d if d is not None else decide([]), d_lb, others


def rids_more_plausible_comparable_lb(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """RIDS retains more plausible trajectories than metric-driven with comparable errors."""
    tau_r, d_dac, d_lb, _ = _rids_metric(b, split)
    return _claim(
        split,
        f"RIDS ({fmt(tau_r, 1) if tau_r else MISSING} m) outperforms metric-driven sampling in "
        "retaining plausible trajectories while maintaining comparable displacement errors",
        'Introduction, contributions: "sampling from a uniform distribution using RIDS '
        "outperforms the metric-driven method in terms of retaining more plausible "
        'trajectories while maintaining comparable displacement errors"',
        f"every (cluster, size): DAC(RIDS) > DAC(metric) beyond {NOISE_SE:g} SE, and "
        f"LB.minADE(RIDS) <= LB.minADE(metric) + {NOISE_SE:g} SE (comparable: tied or lower)",
        f"DAC higher in {d_dac.passed()}; LB.minADE comparable in {d_lb.passed()} (cluster, "
        f"size) pairs; mean LB difference {_mean(d_lb.values())} m",
        d_dac,
        d_lb,
    )


def rids_beats_metric_on_dac(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """RIDS sets have a higher DAC than metric-driven sets (decided at 0.2 m)."""
    tau_r, d, _, others = _rids_metric(b, split)
    return _claim(
        split,
        f"RIDS ({fmt(tau_r, 1) if tau_r else MISSING} m) beats metric-driven sampling on DAC",
        'Results and Discussions: "RIDS was able to retain more trajectories and outperform '
        'the metric-driven method" (the DAC half of the contribution above)',
        f"every (cluster, size): DAC(RIDS) > DAC(metric) beyond {NOISE_SE:g} SE, RIDS at the "
        "paper's 0.2 m",
        f"RIDS > metric in {d.passed()} (cluster, size) pairs; mean DAC difference "
        f"{_mean(d.values())}" + (f" (not judged, {others})" if others else ""),
        d,
    )


def abstract_dac_gain(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """The abstract: up to 10% more DAC than the baselines, competitive displacement errors."""
    tau_r = _rids_tau(b)
    gains: list[Comparison] = []
    lbs: list[Comparison] = []
    for base in BOTH_METHODS:
        pairs = list(_pairs(b, ("rids", tau_r), base, SCENE_CLUSTERS)) if tau_r else []
        for r, rb in pairs:
            c, d_b = _dac_above(r, rb), dac_mean_of(rb)
            if c is not None and d_b:
                gains.append(replace(c, value=c.margin / d_b))
            lbs += _some([_lb_below(r, rb, split, ties_pass=True)])
    d_lb = decide(lbs, split)
    significant = [c for c in gains if c.outcome == PASS]
    best = max(significant, key=lambda c: c.shown, default=None)
    reached = best is not None and best.shown >= ABSTRACT_DAC_GAIN
    v = verdict_of(gains)
    if v not in (NOT_TESTED, TOO_FEW):
        v = HELD if reached else NOT_HELD
    d_gain = Decision(v, tuple(gains), ())
    top = (
        f"{best.shown:+.1%} ({best.sets[0].cluster} {size_label(best.sets[0].requested_size)} "
        f"vs {best.sets[1].sampler})"
        if best is not None
        else "no significant gain"
    )
    per_base = "; ".join(
        f"vs {s}: {sum(c.ok for c in lbs if c.sets[1].sampler == s)}/"
        f"{sum(c.sets[1].sampler == s for c in lbs)}"
        for s, _ in BOTH_METHODS
    )
    return _claim(
        split,
        f"RIDS ({fmt(tau_r, 1) if tau_r else MISSING} m) scene-specific sets achieve up to a "
        "10% improvement in DAC compared to baseline methods while maintaining competitive "
        "displacement errors",
        'abstract: "our method achieves up to a 10% improvement in Driving Area Compliance '
        '(DAC) compared to baseline methods while maintaining competitive displacement errors"',
        "M_0 / M_1 sets, RIDS vs each baseline (metric-driven, Ran-Samp) of the same cluster "
        f"and size: the largest relative DAC gain beyond {NOISE_SE:g} SE is >= "
        f"{ABSTRACT_DAC_GAIN:.0%}, and LB.minADE(RIDS) <= LB.minADE(baseline) + "
        f"{NOISE_SE:g} SE in every pair",
        f"largest significant DAC gain {top} over {len(gains)} pairs; LB.minADE competitive "
        f"{per_base}",
        d_gain,
        d_lb,
    )


def threshold_thins_random_and_raises_dac(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """The 0.2 m threshold removes about 15% of a T_full random set, raises DAC, keeps LB."""
    tau02 = b.tau_near(0.2)
    shares: list[Comparison] = []
    dacs: list[Comparison] = []
    lbs: list[Comparison] = []
    lo, hi = PAPER_REMOVED_RANGE
    if tau02 is not None:
        for k in b.sizes():
            rt = b.get(CLUSTER_ALL, "random-threshold", k, tau02)
            rnd = b.get(CLUSTER_ALL, "random", k)
            if rt is None or rnd is None:
                continue
            share = 1.0 - rt.size / rnd.size  # decided on the mean below, not per size
            shares.append(Comparison(0.0, None, (rt, rnd), share, reads_lb=False, ties_pass=True))
            dacs += _some([_dac_above(rt, rnd)])
            lbs += _some([_lb_below(rt, rnd, split, ties_pass=True)])
    d_share, d_dac, d_lb = decide(shares, split), decide(dacs, split), decide(lbs, split)
    removed = d_share.values()
    if removed:
        mean_removed = float(np.mean(removed))
        v = d_share.verdict
        if v not in (NOT_TESTED, TOO_FEW):
            v = HELD if lo <= mean_removed <= hi else NOT_HELD
        d_share = Decision(v, d_share.kept, d_share.left_out)
        numbers = (
            f"removed {mean_removed:.1%} on average (per size "
            f"{', '.join(f'{x:.1%}' for x in removed)}); DAC raised in {d_dac.passed()}, "
            f"LB.minADE equivalent in {d_lb.passed()} sizes"
        )
    else:
        numbers = "no random and random-threshold@0.2 sets from T_full"
    return _claim(
        split,
        f"the 0.2 m threshold removes about 15% ({lo:.1%}-{hi:.1%}) of a Ran-Samp set, "
        "improves the DAC rate and preserves an equivalent minADE",
        "Table 1 (sizes after the threshold: mean "
        f'{PAPER_REMOVED_MEAN:.1%} removed); Experiments: "reducing the number of trajectories '
        "by approximately 15% ... this process improves the DAC rate while preserving an "
        'equivalent minADE when juxtaposed with simple Ran-Samp set"',
        f"T_full sets: mean removed share within Table 1's range {lo:.1%}-{hi:.1%}; at every "
        f"size DAC(thresholded) > DAC(Ran-Samp) beyond {NOISE_SE:g} SE and LB.minADE"
        f"(thresholded) <= LB.minADE(Ran-Samp) + {NOISE_SE:g} SE",
        numbers,
        d_share,
        d_dac,
        d_lb,
    )


def _own_and_full(b: BuildRecords) -> Iterator[tuple[str, SetRecord, SetRecord]]:
    """(cluster, the cluster's set, the T_full set of the same method and size) where built."""
    for c in SCENE_CLUSTERS:
        for sampler, tau in _size_methods(b):
            for k in b.sizes():
                own, full = b.get(c, sampler, k, tau), b.get(CLUSTER_ALL, sampler, k, tau)
                if own is not None and full is not None:
                    yield c, own, full


SCENE_SPECIFIC_QUOTE: Final[str] = (
    'Results and Discussions: "a scene-specific set generation method, which, when viewed '
    "through the lenses of displacement errors and DAC, gives better performance compared "
    'to an uninformed set"'
)


def scene_specific_beats_t_full(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """A cluster's set beats the T_full set of the same method and size on its queries."""
    d = decide(_some(_lb_below(own, full, split, c) for c, own, full in _own_and_full(b)), split)
    return _claim(
        split,
        "scene-specific sets beat sets from T_full on displacement errors",
        'Table 2 (LB. minADE w/ T_full); Problem formulation: sets from T_full "will '
        'inherently exhibit higher displacement errors compared to scene-specific sets"; '
        + SCENE_SPECIFIC_QUOTE,
        "every (cluster, method, size): the cluster's set has a lower LB.minADE than the T_full "
        f"set of the same method and size on the cluster's queries, beyond {NOISE_SE:g} SE",
        f"LB.minADE(scene-specific) < LB.minADE w/ T_full in {d.passed()} "
        f"(cluster, method, size) triples; mean difference {_mean(d.values())} m",
        d,
    )


def scene_specific_beats_t_full_on_dac(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """A cluster's set has a higher DAC on its scenes than the T_full set of the same kind."""
    d = decide(_some(_dac_above(own, full, c) for c, own, full in _own_and_full(b)), split)
    return _claim(
        split,
        "scene-specific sets beat sets from T_full on DAC",
        SCENE_SPECIFIC_QUOTE,
        "every (cluster, method, size): DAC of the cluster's set > DAC of the T_full set of "
        f"the same method and size, both on the cluster's DAC scenes, beyond {NOISE_SE:g} SE",
        f"DAC(scene-specific) > DAC(T_full set) in {d.passed()} (cluster, method, size) "
        f"triples; mean difference {_mean(d.values())}",
        d,
    )


def rids_keeps_dac_with_lower_lb(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """RIDS has a lower LB.minADE than Ran-Samp and keeps its DAC (a reading of Table 2)."""
    tau_r = _rids_tau(b)
    pairs = list(_pairs(b, ("rids", tau_r), ("random", None))) if tau_r is not None else []
    d_lb = decide(_some(_lb_below(r1, r2, split) for r1, r2 in pairs), split)
    d_dac = decide(_some(_dac_above(r1, r2, ties_pass=True) for r1, r2 in pairs), split)
    return _claim(
        split,
        f"RIDS ({fmt(tau_r, 1) if tau_r else MISSING} m) keeps Ran-Samp's DAC with a "
        "lower LB.minADE",
        "Table 2 (RIDS and Ran-Samp rows: a reading of the table, no sentence of the paper "
        "states it); Experiments, the RIDS paragraph",
        f"every (cluster, size): LB.minADE(RIDS) < LB.minADE(Ran-Samp) beyond {NOISE_SE:g} SE, "
        f"and DAC(RIDS) >= DAC(Ran-Samp) - {NOISE_SE:g} SE (kept: tied or higher)",
        f"LB.minADE(RIDS) < LB.minADE(Ran-Samp) in {d_lb.passed()}; DAC kept in "
        f"{d_dac.passed()} (cluster, size) pairs; mean DAC difference {_mean(d_dac.values())}",
        d_lb,
        d_dac,
    )


def _tables_34(tau: float) -> str:
    return "Table 3" if math.isclose(tau, 0.5) else "Table 4"


ABLATION_QUOTE: Final[str] = (
    'Results and Discussions: ablation studies "to confirm that these improved DAC values '
    'remain improved when performing the RIDS sampling process for different threshold values"'
)


def _rids_dac_improved(b: BuildRecords, tau: float, split: Split) -> Claim:
    """RIDS at ``tau`` keeps the thresholded set's improvement: DAC above Ran-Samp's."""
    t = b.tau_near(tau)
    pairs = list(_pairs(b, ("rids", t), ("random", None))) if t is not None else []
    d = decide(_some(_dac_above(r1, r2) for r1, r2 in pairs), split)
    return _claim(
        split,
        f"RIDS ({tau:g} m) keeps the improved DAC: its DAC remains above Ran-Samp's",
        f"{_tables_34(tau)} (RIDS (DAC) vs Table 1's Ran-Samp); {ABLATION_QUOTE}",
        f"every (cluster, size): DAC(RIDS@{tau:g}m) > DAC(Ran-Samp) beyond {NOISE_SE:g} SE",
        f"RIDS > Ran-Samp on DAC in {d.passed()} (cluster, size) pairs; mean DAC difference "
        f"{_mean(d.values())}",
        d,
    )


def rids_dac_improved_05(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """RIDS at 0.5 m keeps a DAC above Ran-Samp's (Table 3)."""
    return _rids_dac_improved(b, 0.5, split)


def rids_dac_improved_02(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """RIDS at 0.2 m keeps a DAC above Ran-Samp's (Table 4)."""
    return _rids_dac_improved(b, 0.2, split)


def _rids_vs_threshold(b: BuildRecords, tau: float, split: Split) -> Claim:
    """Weaker variant: RIDS at ``tau`` beats the thresholded set on LB and keeps its DAC."""
    t = b.tau_near(tau)
    pairs = list(_pairs(b, ("rids", t), ("random-threshold", t))) if t is not None else []
    d_lb = decide(_some(_lb_below(r1, r2, split) for r1, r2 in pairs), split)
    d_dac = decide(_some(_dac_above(r1, r2, ties_pass=True) for r1, r2 in pairs), split)
    return _claim(
        split,
        f"(weaker variant) RIDS ({tau:g} m) keeps the thresholded set's DAC with a lower LB.minADE",
        f"{_tables_34(tau)} (RIDS vs Thresholded Set's columns, read cell by cell); weaker than "
        "the ablation's sentence (the claim above)",
        f"every (cluster, size): LB.minADE(RIDS) < LB.minADE(Ran-Samp@{tau:g}m) beyond "
        f"{NOISE_SE:g} SE, and DAC(RIDS) >= its DAC - {NOISE_SE:g} SE",
        f"lower LB.minADE in {d_lb.passed()}; DAC kept in {d_dac.passed()} (cluster, size) "
        f"pairs; mean LB difference {_mean(d_lb.values())} m, mean DAC difference "
        f"{_mean(d_dac.values())}",
        d_lb,
        d_dac,
    )


def rids_vs_threshold_05(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """Weaker variant: RIDS vs the thresholded set at 0.5 m (Table 3)."""
    return _rids_vs_threshold(b, 0.5, split)


def rids_vs_threshold_02(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """Weaker variant: RIDS vs the thresholded set at 0.2 m (Table 4)."""
    return _rids_vs_threshold(b, 0.2, split)


def intersection_scores_worse(b: BuildRecords, split: Split = IN_SAMPLE) -> Claim:
    """Both methods have a higher LB.minADE on intersections than on non-intersections."""
    lbs: list[Comparison] = []
    dacs: list[Comparison] = []
    for sampler, tau in BOTH_METHODS:
        for k in b.sizes():
            ri = b.get(CLUSTER_INTERSECTION, sampler, k, tau)
            rn = b.get(CLUSTER_NON_INTERSECTION, sampler, k, tau)
            if ri is None or rn is None:
                continue
            lbs += _some([_lb_below(rn, ri, split)])
            dacs += _some([_dac_above(rn, ri)])
    d_lb = decide(lbs, split)
    lower_dac = sum(c.ok for c in dacs)
    return _claim(
        split,
        "both methods perform worse on intersection sets than on non-intersection sets, as "
        "measured by LB.minADE",
        'Table 2; Experiments: "both methods yield poorer performance in intersection '
        "scenarios compared to non-intersections, as measured between corresponding "
        'LB.minADE metrics"',
        f"every (metric / Ran-Samp, size): LB.minADE(M_1) > LB.minADE(M_0), beyond {NOISE_SE:g} SE",
        f"higher LB.minADE on M_1 in {d_lb.passed()} (method, size) pairs (not judged: lower "
        f"DAC on M_1 in {lower_dac}/{len(dacs)})",
        d_lb,
    )


# Report order.
CLAIM_CHECKS: Final[tuple[ClaimCheck, ...]] = (
    abstract_dac_gain,
    lb_falls_with_size,
    lb_lower_at_largest_size,
    metric_beats_random_on_lb,
    random_beats_metric_on_dac,
    rids_more_plausible_comparable_lb,
    rids_beats_metric_on_dac,
    threshold_thins_random_and_raises_dac,
    scene_specific_beats_t_full,
    scene_specific_beats_t_full_on_dac,
    rids_keeps_dac_with_lower_lb,
    rids_dac_improved_05,
    rids_dac_improved_02,
    rids_vs_threshold_05,
    rids_vs_threshold_02,
    intersection_scores_worse,
)


def claims(b: BuildRecords) -> list[ClaimResult]:
    """Check every claim of :data:`CLAIM_CHECKS` in sample and, with a split, held out."""
    held = b.has_holdout()
    return [
        ClaimResult(check(b, IN_SAMPLE), check(b, HELD_OUT) if held else None)
        for check in CLAIM_CHECKS
    ]


def claims_table(cs: list[ClaimResult]) -> Table:
    """The claims as a table: the verdict (held-out where there is a split), the in-sample one."""
    header = ["Claim", "Verdict", "Decided on", "In-sample verdict", "Differs", "Numbers"]
    header += ["In-sample numbers", "Criterion", "Paper", "Left out (degenerate, in-sample)"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    for r in cs:
        d, i = r.decided, r.in_sample
        differs = "—" if r.held_out is None else ("**differs**" if r.differs else "same")
        rows.append(
            [
                d.claim,
                f"**{d.verdict}**",
                d.split,
                i.verdict,
                differs,
                d.numbers,
                "as decided" if r.held_out is None else i.numbers,
                d.criterion,
                d.reference,
                i.left_out or "—",
            ]
        )
        crows.append(
            [
                d.claim,
                d.verdict,
                d.split,
                i.verdict,
                None if r.held_out is None else r.differs,
                d.numbers,
                i.numbers,
                d.criterion,
                d.reference,
                i.left_out,
            ]
        )
    csv_header = ["claim", "verdict", "decided_on", "in_sample_verdict", "differs", "numbers"]
    csv_header += ["in_sample_numbers", "criterion", "reference", "left_out"]
    n_diff = sum(r.differs for r in cs)
    notes = [
        f"Verdicts: {HELD}, {TIED} (no comparison fails, one is within {NOISE_SE:g} standard "
        f"errors), {NOT_HELD}, {TOO_FEW} (fewer than {MIN_COMPARISONS} comparisons), "
        f"{UNDECIDED}, {NOT_TESTED}. A claim is decided on the held-out split where the build "
        "kept one (displacement figures; DAC has one figure, on the build's DAC scenes), with "
        "the in-sample verdict (the paper's figures) beside it.",
        f"{n_diff} of {len(cs)} claims differ between held-out and in-sample."
        if any(r.held_out is not None for r in cs)
        else "No held-out split in this build: every verdict is in-sample.",
    ]
    return Table(
        "claims", "The paper's claims on this data", header, rows, csv_header, crows, notes
    )
