"""The report on hand-built records: look-ups, and each claim held, tied, not held, too few
to decide and not tested, on held-out figures with the in-sample verdict beside."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from trajset_ros.core.constants import CLUSTER_ALL, CLUSTER_INTERSECTION, CLUSTER_NON_INTERSECTION
from trajset_ros.report import claims as cl
from trajset_ros.report.computed_tables import table1
from trajset_ros.report.records import HELD_OUT, BuildRecords, SetRecord, dac_of, lb_of
from trajset_ros.report.verdicts import MIN_COMPARISONS, Decision, combine
from trajset_ros.sets.registry import SAMPLERS

NI, INT, ALL = CLUSTER_NON_INTERSECTION, CLUSTER_INTERSECTION, CLUSTER_ALL


def rec(
    cluster: str,
    sampler: str,
    k: int,
    lb: float | None = None,
    dac: float | None = None,
    *,
    tau: float | None = None,
    size: int | None = None,
    se: float = 0.001,
    lb_se: float | None = 0.001,
    lb_on: dict[str, float] | None = None,
    dac_on: dict[str, float] | None = None,
    queries: int | None = None,
    pool: int | None = None,
    holdout: float | None = None,
    protocol: dict[str, Any] | None = None,
    holdout_on: dict[str, float] | None = None,
    seed: int | None = None,
) -> SetRecord:
    """A set record with LB.minADE ``lb`` on its own queries (and ``lb_on`` others) and DAC.

    ``queries`` (default 10 k: not degenerate) is the number of its own queries; ``pool`` its
    pool size (default: not recorded, as in older builds); ``lb_se`` the SE of each LB.minADE
    (None: not recorded, as in builds before issue 26). ``holdout`` its held-out LB.minADE
    on its own queries, ``holdout_on`` on others'.
    """
    nq = 10 * k if queries is None else queries

    def m(v: float) -> dict[str, float]:
        doc = {"lb_min_ade": v, "lb_min_fde": 2 * v, "miss_rate": 0.1, "num_queries": nq}
        return doc if lb_se is None else {**doc, "lb_min_ade_se": lb_se}

    lbs = {q: m(v) for q, v in (lb_on or {}).items()}
    if lb is not None:
        lbs[cluster] = m(lb)
    dacs = {q: {"mean": v, "se": se, "n_scenes": 50} for q, v in (dac_on or {}).items()}
    if dac is not None:
        dacs[cluster] = {"mean": dac, "se": se, "n_scenes": 50}
    name = f"{cluster}-{sampler}" + (f"-tau{tau:g}" if tau is not None else "") + f"-k{k}"
    return SetRecord(
        name,
        cluster,
        sampler,
        tau,
        k,
        k if size is None else size,
        lbs,
        dacs,
        pool_size=pool,
        protocol=protocol or {},
        holdout={
            q: m(v)
            for q, v in {
                **(holdout_on or {}),
                **({} if holdout is None else {cluster: holdout}),
            }.items()
        },
        seed=seed,
    )


def build(*records: SetRecord) -> BuildRecords:
    return BuildRecords(list(records))


# ---- records ----


def test_look_ups_and_method_order_follow_the_registry() -> None:
    b = build(
        rec(ALL, "covernet", 100, 0.5),
        rec(ALL, "rids", 100, 0.5, tau=0.5),
        rec(ALL, "rids", 100, 0.5, tau=0.2),
        rec(ALL, "random", 200, 0.5),
        rec(NI, "metric", 100, 0.4, 0.7),
    )
    assert b.methods() == [
        ("metric", None),
        ("random", None),
        ("rids", 0.2),
        ("rids", 0.5),
        ("covernet", None),
    ]
    assert [m[0] for m in b.methods()] == sorted((m[0] for m in b.methods()), key=SAMPLERS.index)
    assert b.sizes() == [100, 200]
    assert b.taus() == [0.2, 0.5]
    assert b.tau_near(0.2 + 1e-12) == 0.2 and b.tau_near(0.3) is None
    assert b.clusters() == [NI, ALL]
    r = b.get(ALL, "rids", 100, 0.2 + 1e-12)
    assert r is not None and r.tau == 0.2
    assert b.get(ALL, "rids", 100) is None


def test_lb_and_dac_of_a_missing_set_or_cluster_are_none() -> None:
    r = rec(ALL, "metric", 100, 0.5, 0.6, lb_on={NI: 0.4})
    assert lb_of(r) == r.own_lb() == 0.5
    assert lb_of(r, NI) == 0.4
    assert lb_of(r, key="lb_min_fde") == 1.0
    assert lb_of(r, INT) is None and lb_of(None) is None
    assert dac_of(r) == (0.6, 0.001)
    assert dac_of(r, NI) is None and dac_of(None) is None


def test_table1_titles_come_from_the_registry() -> None:
    b = build(
        rec(ALL, "metric", 1000, 0.5, 0.6),
        rec(ALL, "random", 1000, 0.7, 0.8),
        rec(ALL, "random-threshold", 1000, 0.72, 0.82, tau=0.2, size=850),
    )
    md = table1(b).markdown()
    assert "**Metric Driven**" in md and "**Ran-Samp (0.2m)**" in md
    assert "1k *(850)*" in md and "0.700 *(0.720)*" in md


# Four sizes: the fewest comparisons a claim is decided on (verdicts.MIN_COMPARISONS).
SIZES = (100, 200, 300, 400)


def at_sizes(
    cluster: str, sampler: str, lb: float | None = None, dac: float | None = None, **kw: Any
) -> list[SetRecord]:
    """The same figures at each of :data:`SIZES` (``lb`` falling by 0.1 a size, if given)."""
    return [
        rec(cluster, sampler, k, None if lb is None else lb - 0.1 * i, dac, **kw)
        for i, k in enumerate(SIZES)
    ]


def test_the_minimum_is_four_comparisons() -> None:
    assert MIN_COMPARISONS == len(SIZES) == 4


# ---- the verdict: held-out and in-sample, the noise rule, too few ----


def test_claims_run_every_check_in_order_in_sample_without_a_split() -> None:
    cs = cl.claims(build())
    assert [c.in_sample.claim for c in cs] == [check(build()).claim for check in cl.CLAIM_CHECKS]
    assert len(cs) == len(cl.CLAIM_CHECKS) == 16
    assert {c.decided.verdict for c in cs} == {cl.NOT_TESTED}
    assert all(c.held_out is None and not c.differs for c in cs)
    assert all(c.decided.reference and c.decided.criterion for c in cs)
    t = cl.claims_table(cs)
    assert t.header[:5] == ["Claim", "Verdict", "Decided on", "In-sample verdict", "Differs"]
    assert t.rows[0][1:5] == [f"**{cl.NOT_TESTED}**", "in-sample", cl.NOT_TESTED, "—"]
    assert t.notes[-1] == "No held-out split in this build: every verdict is in-sample."


def test_a_claim_is_decided_held_out_with_the_in_sample_verdict_beside() -> None:
    # In sample metric beats random; held out the order reverses (the in-sample bias).
    b = build(
        *[rec(NI, "metric", k, 0.5, holdout=0.9) for k in SIZES],  # ratio 1.8: not flagged
        *[rec(NI, "random", k, 0.7, holdout=0.7) for k in SIZES],
    )
    (r,) = [c for c in cl.claims(b) if c.in_sample.claim.startswith("metric-driven sets beat")]
    assert r.in_sample.verdict == cl.HELD and r.in_sample.split == "in-sample"
    assert r.held_out is not None and r.held_out.split == "held-out"
    assert r.decided.verdict == cl.NOT_HELD and r.differs
    row = cl.claims_table(cl.claims(b)).rows[
        [c.in_sample.claim for c in cl.claims(b)].index(r.in_sample.claim)
    ]
    assert row[1:5] == [f"**{cl.NOT_HELD}**", "held-out", cl.HELD, "**differs**"]


def test_the_noise_rule_ties_differences_within_2_se() -> None:
    def verdict(gap: float, lb_se: float | None = 0.01) -> str:
        b = build(
            *at_sizes(NI, "metric", 0.7 - gap, lb_se=lb_se),
            *at_sizes(NI, "random", 0.7, lb_se=lb_se),
        )
        return cl.metric_beats_random_on_lb(b).verdict

    # 2 SE of the difference: 2 * hypot(0.01, 0.01) = 0.028
    assert verdict(0.05) == cl.HELD
    assert verdict(0.02) == cl.TIED
    assert verdict(-0.02) == cl.TIED
    assert verdict(-0.05) == cl.NOT_HELD
    # an older build without SEs: no tie band
    assert verdict(0.02, lb_se=None) == cl.HELD
    # one rule for DAC too: RIDS 0.6886 vs metric 0.6929, SE 0.013 each, is a tie
    c = cl.rids_beats_metric_on_dac(
        build(
            *at_sizes(NI, "metric", dac=0.6929, se=0.013),
            *at_sizes(NI, "rids", dac=0.6886, se=0.013, tau=0.2),
        )
    )
    assert c.verdict == cl.TIED and c.numbers.startswith("RIDS > metric in 0/4 (4 tied)")


def test_fewer_than_four_comparisons_are_too_few_to_decide() -> None:
    b = build(*at_sizes(NI, "metric", 0.5)[:3], *at_sizes(NI, "random", 0.7)[:3])
    c = cl.metric_beats_random_on_lb(b)
    assert c.verdict == cl.TOO_FEW and "3/3" in c.numbers
    assert cl.metric_beats_random_on_lb(build(rec(NI, "metric", 100, 0.5))).verdict == cl.NOT_TESTED


def test_combine_precedence() -> None:
    def d(v: str) -> Decision:
        return Decision(v, (), ())

    assert combine(d(cl.HELD), d(cl.TIED)) == cl.TIED
    assert combine(d(cl.TIED), d(cl.TOO_FEW)) == cl.TOO_FEW
    assert combine(d(cl.TOO_FEW), d(cl.NOT_HELD)) == cl.NOT_HELD
    assert combine(d(cl.HELD), d(cl.NOT_TESTED)) == cl.NOT_TESTED
    assert combine(d(cl.HELD), d(cl.HELD)) == cl.HELD


# ---- each claim ----


def test_lb_decreases_consistently_and_the_weaker_ends_only_variant() -> None:
    falling = build(*at_sizes(ALL, "metric", 1.0), *at_sizes(ALL, "random", 1.2))
    c = cl.lb_falls_with_size(falling)
    assert c.verdict == cl.HELD
    assert c.numbers == (
        "lower at the next size in 6/6 steps (cluster x method x step); T_full metric: 1.000 "
        "(100) -> 0.700 (400); random: 1.200 (100) -> 0.900 (400)"
    )
    bumpy = [rec(ALL, "metric", k, v) for k, v in zip(SIZES, (1.0, 1.1, 0.9, 0.8), strict=True)]
    bumpy += at_sizes(ALL, "random", 1.2)
    assert cl.lb_falls_with_size(build(*bumpy)).verdict == cl.NOT_HELD
    weaker = cl.lb_lower_at_largest_size(
        build(*bumpy, *at_sizes(NI, "metric", 0.9), *at_sizes(NI, "random", 1.0))
    )
    assert weaker.verdict == cl.HELD and weaker.claim.startswith("(weaker variant)")
    assert cl.lb_falls_with_size(build(*at_sizes(ALL, "covernet", 1.0))).verdict == cl.NOT_TESTED


def test_random_beats_metric_on_dac() -> None:
    held = cl.random_beats_metric_on_dac(
        build(*at_sizes(INT, "metric", dac=0.6), *at_sizes(INT, "random", dac=0.8))
    )
    assert held.verdict == cl.HELD
    assert (
        held.numbers == "Ran-Samp > metric in 4/4 (cluster, size) pairs; mean DAC difference 0.200"
    )
    tie = cl.random_beats_metric_on_dac(
        build(*at_sizes(INT, "metric", dac=0.8), *at_sizes(INT, "random", dac=0.8))
    )
    assert tie.verdict == cl.TIED


def _threshold_build(
    size: int, dac_rt: float | None, tau: float = 0.2, lb_rt: float = 0.7
) -> BuildRecords:
    return build(
        *[rec(ALL, "random", k, 0.7, 0.60) for k in (1000, 2000, 3000, 4000)],
        *[
            rec(ALL, "random-threshold", k, lb_rt, dac_rt, tau=tau, size=size * k // 1000)
            for k in (1000, 2000, 3000, 4000)
        ],
    )


def test_threshold_thins_random_improves_dac_and_keeps_lb() -> None:
    held = cl.threshold_thins_random_and_raises_dac(_threshold_build(850, 0.65))
    assert held.verdict == cl.HELD
    assert held.numbers == (
        "removed 15.0% on average (per size 15.0%, 15.0%, 15.0%, 15.0%); DAC raised in 4/4, "
        "LB.minADE equivalent in 4/4 sizes"
    )
    # Table 1's own range: 1 - 854/1000 = 14.6% to 1 - 4023/5000 = 19.5% (not 15% ± 5%).
    assert "mean removed share within Table 1's range 14.6%-19.5%" in held.criterion
    assert pytest.approx((0.146, 0.1954)) == cl.PAPER_REMOVED_RANGE
    assert f"{cl.PAPER_REMOVED_MEAN:.3f}" == "0.177"
    at_the_edges = [
        cl.threshold_thins_random_and_raises_dac(_threshold_build(n, 0.65)).verdict
        for n in (854, 805, 860, 800)
    ]
    assert at_the_edges == [cl.HELD, cl.HELD, cl.NOT_HELD, cl.NOT_HELD]
    assert (
        cl.threshold_thins_random_and_raises_dac(_threshold_build(850, 0.55)).verdict == cl.NOT_HELD
    )
    # "improves the DAC rate": a DAC within the noise is a tie, not an improvement
    assert cl.threshold_thins_random_and_raises_dac(_threshold_build(850, 0.601)).verdict == cl.TIED
    # "preserving an equivalent minADE": 0.1 m worse is not equivalent
    assert (
        cl.threshold_thins_random_and_raises_dac(_threshold_build(850, 0.65, lb_rt=0.8)).verdict
        == cl.NOT_HELD
    )
    other_tau = cl.threshold_thins_random_and_raises_dac(_threshold_build(850, 0.65, tau=0.5))
    assert other_tau.verdict == cl.NOT_TESTED
    assert other_tau.numbers == "no random and random-threshold@0.2 sets from T_full"


def test_scene_specific_beats_t_full_on_its_queries() -> None:
    held = cl.scene_specific_beats_t_full(
        build(
            *at_sizes(NI, "metric", 0.5),
            *[rec(ALL, "metric", k, 0.5, lb_on={NI: 0.6}) for k in SIZES],
        )
    )
    assert held.verdict == cl.HELD
    assert "in 4/4 (cluster, method, size) triples" in held.numbers
    untested = cl.scene_specific_beats_t_full(
        build(*at_sizes(NI, "metric", 0.5), *at_sizes(ALL, "metric", 0.55))
    )
    assert untested.verdict == cl.NOT_TESTED


def _rids_metric(lb_rids: float, dac_rids: float) -> BuildRecords:
    return build(
        *[rec(c, "metric", k, 0.50, 0.60) for c in (NI, INT) for k in (100, 200)],
        *[rec(c, "random", k, 0.70, 0.80) for c in (NI, INT) for k in (100, 200)],
        *[rec(c, "rids", k, lb_rids, dac_rids, tau=0.2) for c in (NI, INT) for k in (100, 200)],
    )


def test_rids_against_metric_as_the_paper_states_it_and_the_dac_half() -> None:
    comparable = _rids_metric(0.501, 0.70)
    c = cl.rids_more_plausible_comparable_lb(comparable)
    assert c.verdict == cl.HELD and "comparable displacement errors" in c.claim
    assert "Introduction, contributions" in c.reference
    higher_lb = _rids_metric(0.60, 0.70)
    assert cl.rids_more_plausible_comparable_lb(higher_lb).verdict == cl.NOT_HELD
    # the DAC half alone is its own claim
    assert cl.rids_beats_metric_on_dac(higher_lb).verdict == cl.HELD


def test_the_abstracts_up_to_10_percent_dac_with_competitive_errors() -> None:
    # RIDS 0.70 vs metric 0.60 (+16.7%) and Ran-Samp 0.80 (-12.5%); LB 0.50 vs 0.50 and 0.70
    c = cl.abstract_dac_gain(_rids_metric(0.50, 0.70))
    assert c.verdict == cl.HELD
    assert c.numbers.startswith(
        "largest significant DAC gain +16.7% (non_intersection 100 vs metric)"
    )
    assert "competitive vs metric: 4/4; vs random: 4/4" in c.numbers
    assert cl.abstract_dac_gain(_rids_metric(0.50, 0.63)).verdict == cl.NOT_HELD  # +5%
    assert (
        cl.abstract_dac_gain(_rids_metric(0.60, 0.70)).verdict == cl.NOT_HELD
    )  # LB not competitive
    assert "abstract" in c.reference


def _rids_random(
    lb_rids: float, dac_rids: float, *, tau: float = 0.2, se: float = 0.001
) -> BuildRecords:
    return build(
        *at_sizes(ALL, "random", 0.6, 0.80, se=se),
        *at_sizes(ALL, "rids", lb_rids, dac_rids, tau=tau, se=se),
    )


def test_rids_keeps_ransamps_dac_with_a_lower_lb() -> None:
    held = cl.rids_keeps_dac_with_lower_lb(_rids_random(0.5, 0.80))
    assert held.verdict == cl.HELD
    assert held.claim == "RIDS (0.2 m) keeps Ran-Samp's DAC with a lower LB.minADE"
    assert "Table 2" in held.reference and "no sentence" in held.reference
    assert cl.rids_keeps_dac_with_lower_lb(_rids_random(0.65, 0.81)).verdict == cl.NOT_HELD
    assert cl.rids_keeps_dac_with_lower_lb(_rids_random(0.5, 0.77)).verdict == cl.NOT_HELD
    # kept: within 2 SE of the difference, 2 * hypot(0.05, 0.05) = 0.141
    assert cl.rids_keeps_dac_with_lower_lb(_rids_random(0.5, 0.70, se=0.05)).verdict == cl.HELD
    assert cl.rids_keeps_dac_with_lower_lb(_rids_random(0.5, 0.80, tau=0.5)).claim.startswith(
        "RIDS (0.5 m)"
    )
    untested = cl.rids_keeps_dac_with_lower_lb(build(*at_sizes(ALL, "random", 0.6, 0.8)))
    assert untested.verdict == cl.NOT_TESTED and untested.claim.startswith("RIDS (— m)")


@pytest.mark.parametrize(
    ("improved", "weaker", "tau"),
    [
        (cl.rids_dac_improved_05, cl.rids_vs_threshold_05, 0.5),
        (cl.rids_dac_improved_02, cl.rids_vs_threshold_02, 0.2),
    ],
)
def test_rids_keeps_the_improved_dac_and_the_weaker_variant(
    improved: cl.ClaimCheck, weaker: cl.ClaimCheck, tau: float
) -> None:
    def b(dac_rids: float, t: float = tau) -> BuildRecords:
        return build(
            *at_sizes(ALL, "random", 0.70, 0.60),
            *at_sizes(ALL, "random-threshold", 0.72, 0.66, tau=t),
            *at_sizes(ALL, "rids", 0.65, dac_rids, tau=t),
        )

    table = "Table 3" if tau == 0.5 else "Table 4"
    # RIDS's DAC 0.65: below the thresholded set's 0.66 but above Ran-Samp's 0.60
    c = improved(b(0.65))
    assert c.verdict == cl.HELD and table in c.reference and "remain improved" in c.reference
    w = weaker(b(0.65))
    assert w.verdict == cl.NOT_HELD and w.claim.startswith("(weaker variant)")
    assert weaker(b(0.66)).verdict == cl.HELD
    assert improved(b(0.60)).verdict == cl.TIED
    assert improved(b(0.65, 0.2 if tau == 0.5 else 0.5)).verdict == cl.NOT_TESTED


def test_intersection_sets_score_worse_on_lb_for_both_methods() -> None:
    def b(lb_int: float, dac_int: float) -> BuildRecords:
        return build(
            *[rec(INT, m, k, lb_int, dac_int) for m in ("metric", "random") for k in (100, 200)],
            *[rec(NI, m, k, 0.5, 0.7) for m in ("metric", "random") for k in (100, 200)],
        )

    held = cl.intersection_scores_worse(b(0.7, 0.8))  # DAC is not part of the sentence
    assert held.verdict == cl.HELD
    assert held.numbers == (
        "higher LB.minADE on M_1 in 4/4 (method, size) pairs (not judged: lower DAC on M_1 in 0/4)"
    )
    assert cl.intersection_scores_worse(b(0.4, 0.5)).verdict == cl.NOT_HELD


@pytest.mark.parametrize("check", cl.CLAIM_CHECKS)
def test_every_claim_is_untested_on_an_empty_build(check: cl.ClaimCheck) -> None:
    assert check(build()).verdict == cl.NOT_TESTED
    assert check(build(), HELD_OUT).verdict == cl.NOT_TESTED


PAPER = Path("/work/shared/paper")


def _live_and_commented() -> tuple[str, str]:
    """The paper's live text and its commented-out (``%``) lines, LaTeX markup dropped."""
    text = next(PAPER.glob("*.txt")).read_text()

    def plain(s: str) -> str:
        s = re.sub(r"\\(?:textit|textbf|cref|ref|textcolor\{\w+\})\{([^}]*)\}", r"\1", s)
        s = s.replace("\\%", "%").replace("$", "").replace("\\", "")
        return re.sub(r"\s+", " ", s)

    live = [ln for ln in text.splitlines() if not ln.lstrip().startswith("%")]
    dead = [ln.lstrip()[1:] for ln in text.splitlines() if ln.lstrip().startswith("%")]
    return plain("\n".join(live)), plain("\n".join(dead))


@pytest.mark.skipif(not PAPER.is_dir(), reason="the paper's LaTeX is not on this machine")
def test_claims_quote_only_the_papers_live_text() -> None:
    live, dead = _live_and_commented()
    assert "outperforms metric-driven sampling in terms of trajectory admissibility" in dead
    b = build()
    quoted = 0
    for check in cl.CLAIM_CHECKS:
        for quote in re.findall(r'"([^"]+)"', check(b).reference):
            for part in quote.split(" ... "):
                assert part in live, (check.__name__, part)
                quoted += 1
    assert quoted >= 12
