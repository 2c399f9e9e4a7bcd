"""The report on hand-built records: each claim held, not held and not tested; look-ups; order."""

from __future__ import annotations

from typing import Any

import pytest

from trajset_ros.core.constants import CLUSTER_ALL, CLUSTER_INTERSECTION, CLUSTER_NON_INTERSECTION
from trajset_ros.report import claims as cl
from trajset_ros.report.records import BuildRecords, SetRecord, dac_of, lb_of
from trajset_ros.report.tables import table1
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
    lb_on: dict[str, float] | None = None,
    dac_on: dict[str, float] | None = None,
    queries: int | None = None,
    pool: int | None = None,
    holdout: float | None = None,
    protocol: dict[str, Any] | None = None,
) -> SetRecord:
    """A set record with LB.minADE ``lb`` on its own queries (and ``lb_on`` others) and DAC.

    ``queries`` (default 10 k: not degenerate) is the number of its own queries; ``pool`` its
    pool size (default: not recorded, as in older builds).
    """
    nq = 10 * k if queries is None else queries

    def m(v: float) -> dict[str, float]:
        return {"lb_min_ade": v, "lb_min_fde": 2 * v, "miss_rate": 0.1, "num_queries": nq}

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
        holdout={} if holdout is None else {cluster: m(holdout)},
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


# ---- claims, each held / not held / not tested ----


def test_claims_run_every_check_in_order() -> None:
    cs = cl.claims(build())
    assert [c.claim for c in cs] == [check(build()).claim for check in cl.CLAIM_CHECKS]
    assert len(cs) == len(cl.CLAIM_CHECKS) == 11
    assert {c.verdict for c in cs} == {cl.NOT_TESTED}
    assert all(c.reference and c.criterion for c in cs)
    t = cl.claims_table(cs)
    assert t.header == [
        "Claim",
        "On this data",
        "Numbers",
        "Criterion",
        "Paper",
        "Left out (degenerate)",
    ]
    assert t.rows[0][1] == f"**{cl.NOT_TESTED}**" and t.rows[0][5] == "—"


def test_lb_falls_with_size() -> None:
    held = cl.lb_falls_with_size(build(rec(ALL, "metric", 100, 1.0), rec(ALL, "metric", 200, 0.8)))
    assert held.verdict == cl.HELD
    assert held.numbers == (
        "largest < smallest size in 1/1 series (cluster x method); monotone in 1/1; "
        "T_full metric: 1.000 (100) -> 0.800 (200)"
    )
    not_held = cl.lb_falls_with_size(
        build(rec(NI, "random", 100, 1.0), rec(NI, "random", 200, 1.2))
    )
    assert not_held.verdict == cl.NOT_HELD
    assert "in 0/1 series" in not_held.numbers and not_held.numbers.endswith("T_full —")
    one_size = cl.lb_falls_with_size(build(rec(ALL, "metric", 100, 1.0)))
    assert one_size.verdict == cl.NOT_TESTED


def test_lb_falls_with_size_counts_non_monotone_series() -> None:
    c = cl.lb_falls_with_size(
        build(
            rec(ALL, "metric", 100, 1.0), rec(ALL, "metric", 200, 1.1), rec(ALL, "metric", 300, 0.9)
        )
    )
    assert c.verdict == cl.HELD
    assert "monotone in 0/1" in c.numbers


def test_lb_falls_with_size_ignores_covernet() -> None:
    c = cl.lb_falls_with_size(build(rec(ALL, "covernet", 100, 1.0), rec(ALL, "covernet", 200, 1.2)))
    assert c.verdict == cl.NOT_TESTED


def test_metric_beats_random_on_lb() -> None:
    held = cl.metric_beats_random_on_lb(
        build(rec(ALL, "metric", 100, 0.5), rec(ALL, "random", 100, 0.7))
    )
    assert held.verdict == cl.HELD
    assert held.numbers == "metric < random in 1/1 (cluster, size) pairs; mean difference -0.200 m"
    not_held = cl.metric_beats_random_on_lb(
        build(
            rec(ALL, "metric", 100, 0.5),
            rec(ALL, "random", 100, 0.7),
            rec(NI, "metric", 100, 0.8),
            rec(NI, "random", 100, 0.7),
        )
    )
    assert not_held.verdict == cl.NOT_HELD
    assert "in 1/2 (cluster, size)" in not_held.numbers
    untested = cl.metric_beats_random_on_lb(build(rec(ALL, "metric", 100, 0.5)))
    assert untested.verdict == cl.NOT_TESTED
    assert "0/0" in untested.numbers and "difference — m" in untested.numbers


def test_random_beats_metric_on_dac() -> None:
    held = cl.random_beats_metric_on_dac(
        build(rec(INT, "metric", 100, dac=0.6), rec(INT, "random", 100, dac=0.8))
    )
    assert held.verdict == cl.HELD
    assert held.numbers == (
        "random > metric in 1/1 (cluster, size) pairs; mean DAC difference 0.200"
    )
    not_held = cl.random_beats_metric_on_dac(
        build(rec(INT, "metric", 100, dac=0.8), rec(INT, "random", 100, dac=0.8))
    )
    assert not_held.verdict == cl.NOT_HELD
    untested = cl.random_beats_metric_on_dac(
        build(rec(INT, "metric", 100, 0.5), rec(INT, "random", 100, 0.6))
    )
    assert untested.verdict == cl.NOT_TESTED


def _threshold_build(size: int, dac_rt: float | None, tau: float = 0.2) -> BuildRecords:
    return build(
        rec(ALL, "random", 1000, 0.7, 0.60),
        rec(ALL, "random-threshold", 1000, 0.72, dac_rt, tau=tau, size=size),
    )


def test_threshold_thins_random_and_raises_dac() -> None:
    held = cl.threshold_thins_random_and_raises_dac(_threshold_build(850, 0.65))
    assert held.verdict == cl.HELD
    assert held.numbers == "removed 15.0% on average (per size 15.0%); DAC raised in 1/1 sizes"
    # Table 1's own range: 1 - 854/1000 = 14.6% to 1 - 4023/5000 = 19.5% (not 15% ± 5%).
    assert held.criterion.startswith(
        "T_full sets: mean removed share within Table 1's range 14.6%-19.5%"
    )
    assert pytest.approx((0.146, 0.1954)) == cl.PAPER_REMOVED_RANGE
    assert f"{cl.PAPER_REMOVED_MEAN:.3f}" == "0.177"
    at_the_edges = [
        cl.threshold_thins_random_and_raises_dac(_threshold_build(n, 0.60)).verdict
        for n in (854, 805, 860, 800)
    ]
    assert at_the_edges == [cl.HELD, cl.HELD, cl.NOT_HELD, cl.NOT_HELD]
    too_few_removed = cl.threshold_thins_random_and_raises_dac(_threshold_build(980, 0.65))
    assert too_few_removed.verdict == cl.NOT_HELD
    assert "removed 2.0% on average" in too_few_removed.numbers
    dac_lowered = cl.threshold_thins_random_and_raises_dac(_threshold_build(850, 0.55))
    assert dac_lowered.verdict == cl.NOT_HELD
    assert "DAC raised in 0/1 sizes" in dac_lowered.numbers
    no_dac = cl.threshold_thins_random_and_raises_dac(_threshold_build(850, None))
    assert no_dac.verdict == cl.NOT_HELD


def test_threshold_claim_needs_the_0_2_m_sets_from_t_full() -> None:
    other_tau = cl.threshold_thins_random_and_raises_dac(_threshold_build(850, 0.65, tau=0.5))
    assert other_tau.verdict == cl.NOT_TESTED
    assert other_tau.numbers == "no random and random-threshold@0.2 sets from T_full"
    scene_specific = build(
        rec(NI, "random", 1000, 0.7, 0.60),
        rec(NI, "random-threshold", 1000, 0.72, 0.65, tau=0.2, size=850),
    )
    assert cl.threshold_thins_random_and_raises_dac(scene_specific).verdict == cl.NOT_TESTED


def test_scene_specific_beats_t_full() -> None:
    held = cl.scene_specific_beats_t_full(
        build(rec(NI, "metric", 100, 0.5), rec(ALL, "metric", 100, 0.55, lb_on={NI: 0.6}))
    )
    assert held.verdict == cl.HELD
    assert held.numbers == (
        "LB.minADE(scene-specific) < LB.minADE w/ T_full in 1/1 (cluster, method, size) "
        "triples; mean difference -0.100 m"
    )
    not_held = cl.scene_specific_beats_t_full(
        build(
            rec(INT, "rids", 100, 0.7, tau=0.2),
            rec(ALL, "rids", 100, 0.6, tau=0.2, lb_on={INT: 0.6}),
        )
    )
    assert not_held.verdict == cl.NOT_HELD
    untested = cl.scene_specific_beats_t_full(
        build(rec(NI, "metric", 100, 0.5), rec(ALL, "metric", 100, 0.55))
    )
    assert untested.verdict == cl.NOT_TESTED


def _rids_build(
    lb_rids: float, dac_rids: float, *, tau: float = 0.2, se: float = 0.001
) -> BuildRecords:
    return build(
        rec(ALL, "random", 100, 0.6, 0.80, se=se),
        rec(ALL, "rids", 100, lb_rids, dac_rids, tau=tau, se=se),
    )


def test_rids_keeps_dac_with_lower_lb() -> None:
    held = cl.rids_keeps_dac_with_lower_lb(_rids_build(0.5, 0.80))
    assert held.verdict == cl.HELD
    assert held.claim == "RIDS (0.2 m) keeps Ran-Samp's DAC with a lower LB.minADE"
    assert held.numbers == (
        "LB.minADE(RIDS) < LB.minADE(Ran-Samp) in 1/1; DAC kept in 1/1 (cluster, size) pairs; "
        "mean DAC difference 0.000"
    )
    assert "Table 2" in held.reference
    assert cl.rids_keeps_dac_with_lower_lb(_rids_build(0.65, 0.81)).verdict == cl.NOT_HELD
    dac_lost = cl.rids_keeps_dac_with_lower_lb(_rids_build(0.5, 0.77))
    assert dac_lost.verdict == cl.NOT_HELD
    assert "DAC kept in 0/1" in dac_lost.numbers
    # the tolerance is 2 SE of the difference: 2 * hypot(0.05, 0.05) = 0.141
    assert cl.rids_keeps_dac_with_lower_lb(_rids_build(0.5, 0.70, se=0.05)).verdict == cl.HELD
    untested = cl.rids_keeps_dac_with_lower_lb(build(rec(ALL, "random", 100, 0.6, 0.8)))
    assert untested.verdict == cl.NOT_TESTED
    assert untested.claim.startswith("RIDS (— m)")


def test_rids_dac_tolerance_has_no_2_percent_floor() -> None:
    # The paper's ±2% is Ran-Samp's seed-to-seed variance, not a DAC tolerance: a DAC 0.01
    # lower with SE 0.001 (2 SE of the difference: 0.0028) is lost, not kept.
    c = cl.rids_keeps_dac_with_lower_lb(_rids_build(0.5, 0.79))
    assert c.verdict == cl.NOT_HELD
    assert "DAC kept in 0/1" in c.numbers and "2 SE of the difference" in c.criterion


def test_rids_claim_uses_the_smallest_tau_without_0_2() -> None:
    c = cl.rids_keeps_dac_with_lower_lb(_rids_build(0.5, 0.80, tau=0.5))
    assert c.verdict == cl.HELD
    assert c.claim.startswith("RIDS (0.5 m)")


def test_rids_claim_needs_both_lb_and_dac() -> None:
    no_dac = build(rec(ALL, "random", 100, 0.6), rec(ALL, "rids", 100, 0.5, tau=0.2))
    assert cl.rids_keeps_dac_with_lower_lb(no_dac).verdict == cl.NOT_TESTED


def test_intersection_scores_worse() -> None:
    held = cl.intersection_scores_worse(
        build(rec(INT, "metric", 100, 0.7, 0.5), rec(NI, "metric", 100, 0.5, 0.7))
    )
    assert held.verdict == cl.HELD
    assert held.numbers == "higher LB.minADE in 1/1, lower DAC in 1/1 (method, size) pairs"
    lb_better = cl.intersection_scores_worse(
        build(rec(INT, "metric", 100, 0.4, 0.5), rec(NI, "metric", 100, 0.5, 0.7))
    )
    assert lb_better.verdict == cl.NOT_HELD
    dac_better = cl.intersection_scores_worse(
        build(rec(INT, "metric", 100, 0.7, 0.8), rec(NI, "metric", 100, 0.5, 0.7))
    )
    assert dac_better.verdict == cl.NOT_HELD
    untested = cl.intersection_scores_worse(build(rec(INT, "metric", 100, 0.7, 0.5)))
    assert untested.verdict == cl.NOT_TESTED


def test_intersection_claim_is_decided_on_lb_when_no_dac_was_measured() -> None:
    c = cl.intersection_scores_worse(
        build(rec(INT, "random", 100, 0.7), rec(NI, "random", 100, 0.5))
    )
    assert c.verdict == cl.HELD
    assert "lower DAC in 0/0" in c.numbers


@pytest.mark.parametrize("check", cl.CLAIM_CHECKS)
def test_every_claim_is_untested_on_an_empty_build(check: cl.ClaimCheck) -> None:
    c = check(build())
    assert c.verdict == cl.NOT_TESTED
