"""Degenerate sets and the claims added for issue 14, on hand-built records: held, not held,
not tested and undecided (degenerate)."""

from __future__ import annotations

import pytest
from test_report import ALL, INT, NI, build, rec

from trajset_ros.report import claims as cl
from trajset_ros.report.degenerate import degenerate_reason, degenerate_table, is_degenerate
from trajset_ros.report.records import BuildRecords
from trajset_ros.report.verdicts import Comparison, combine, decide

# ---- degenerate sets ----


def test_degenerate_marks_k_over_half_the_pool_and_too_few_queries() -> None:
    assert degenerate_reason(rec(NI, "random", 1000, 0.5, queries=2000, pool=2000)) is None
    over_pool = degenerate_reason(rec(NI, "random", 1000, 0.5, queries=5000, pool=1999))
    assert over_pool == "K=1000 > 0.5 of its pool (1999)"
    few_queries = degenerate_reason(rec(NI, "random", 1000, 0.5, queries=1999, pool=8000))
    assert few_queries == "1999 queries < 2K (2000)"
    # No pool recorded (an older build): the set's own queries were its pool.
    both = degenerate_reason(rec(NI, "random", 1000, 0.5, queries=1500))
    assert both == "K=1000 > 0.5 of its pool (= its queries) (1500); 1500 queries < 2K (2000)"
    # K is what the set holds: a 1k CoverNet cover of 600 anchors in a pool of 1500 is fine.
    assert not is_degenerate(rec(NI, "covernet", 1000, 0.5, size=600, queries=1500, pool=1500))
    assert not is_degenerate(None)
    # Nothing recorded about queries or pool: nothing to judge.
    bare = rec(NI, "random", 1000, dac=0.5)
    assert degenerate_reason(bare) is None


def test_degenerate_table_lists_the_marked_sets() -> None:
    t = degenerate_table(
        build(
            rec(ALL, "covernet", 2000, 0.1, size=1200, queries=2000, pool=2000),
            rec(ALL, "metric", 500, 0.3, queries=2000, pool=2000),
        )
    )
    assert [r[0] for r in t.rows] == ["all-covernet-k2000"]
    assert t.rows[0][3] == "2k (1200)"
    assert t.notes[-1] == "1 of 2 sets are degenerate."
    assert degenerate_table(build()).notes[-1] == "No set of this build is degenerate."


def test_decide_leaves_out_degenerate_comparisons() -> None:
    good = rec(NI, "random", 100, 0.5)
    bad = rec(NI, "metric", 100, 0.5, queries=150)
    d = decide([Comparison(True, (good,)), Comparison(False, (good, bad))])
    assert d.verdict == cl.HELD and len(d.kept) == 1 and len(d.left_out) == 1
    assert decide([Comparison(False, (bad,))]).verdict == cl.UNDECIDED
    assert decide([Comparison(False, (good,))]).verdict == cl.NOT_HELD
    assert decide([]).verdict == cl.NOT_TESTED
    held, untested = decide([Comparison(True, (good,))]), decide([])
    undecided = decide([Comparison(True, (bad,))])
    assert combine(held, undecided) == cl.UNDECIDED
    assert combine(held, untested) == cl.NOT_TESTED
    assert combine(undecided, decide([Comparison(False, (good,))])) == cl.NOT_HELD
    assert combine(held, held) == cl.HELD


# A build where each claim below holds, and the same build with every set degenerate.
def _held_build(queries: int | None = None) -> list[tuple[cl.ClaimCheck, BuildRecords]]:
    q = queries
    return [
        (
            cl.metric_beats_random_on_lb,
            build(rec(NI, "metric", 100, 0.5, queries=q), rec(NI, "random", 100, 0.7, queries=q)),
        ),
        (
            cl.lb_falls_with_size,
            build(rec(NI, "metric", 100, 0.9, queries=q), rec(NI, "metric", 200, 0.5, queries=q)),
        ),
        (
            cl.intersection_scores_worse,
            build(
                rec(INT, "metric", 100, 0.7, 0.5, queries=q),
                rec(NI, "metric", 100, 0.5, 0.7, queries=q),
            ),
        ),
    ]


@pytest.mark.parametrize("index", range(3))
def test_a_claim_decided_only_by_degenerate_sets_is_undecided(index: int) -> None:
    check, b = _held_build()[index]
    assert check(b).verdict == cl.HELD
    check, b = _held_build(queries=150)[index]
    c = check(b)
    assert c.verdict == cl.UNDECIDED
    assert "degenerate sets left out" in c.left_out and "queries < 2K (200)" in c.left_out


def test_a_failing_degenerate_pair_does_not_decide_a_claim() -> None:
    c = cl.metric_beats_random_on_lb(
        build(
            rec(NI, "metric", 100, 0.5),
            rec(NI, "random", 100, 0.7),
            # a tie at LB 0: K = the whole cluster
            rec(INT, "metric", 100, 0.0, queries=100),
            rec(INT, "random", 100, 0.0, queries=100),
        )
    )
    assert c.verdict == cl.HELD
    assert c.numbers.startswith("metric < random in 1/1")
    assert c.left_out.startswith("1 comparison(s) with degenerate sets left out (1 would fail)")


# ---- RIDS vs metric on DAC (the abstract) ----


def test_rids_beats_metric_on_dac() -> None:
    held = cl.rids_beats_metric_on_dac(
        build(rec(NI, "metric", 100, dac=0.6), rec(NI, "rids", 100, dac=0.7, tau=0.2))
    )
    assert held.verdict == cl.HELD
    assert held.claim == "RIDS (0.2 m) beats metric-driven sampling on DAC"
    assert held.numbers == "RIDS > metric in 1/1 (cluster, size) pairs; mean DAC difference 0.100"
    assert "abstract" in held.reference
    not_held = cl.rids_beats_metric_on_dac(
        build(rec(NI, "metric", 100, dac=0.7), rec(NI, "rids", 100, dac=0.7, tau=0.2))
    )
    assert not_held.verdict == cl.NOT_HELD
    untested = cl.rids_beats_metric_on_dac(build(rec(NI, "metric", 100, dac=0.7)))
    assert untested.verdict == cl.NOT_TESTED


def test_rids_beats_metric_is_judged_at_0_2_m_and_shows_other_taus() -> None:
    c = cl.rids_beats_metric_on_dac(
        build(
            rec(NI, "metric", 100, dac=0.6),
            rec(NI, "rids", 100, dac=0.7, tau=0.2),
            rec(NI, "rids", 100, dac=0.5, tau=0.5),
        )
    )
    assert c.verdict == cl.HELD
    assert c.numbers.endswith("(not judged, at 0.5 m: 0/1)")


# ---- scene-specific vs T_full on DAC ----


def test_scene_specific_beats_t_full_on_dac() -> None:
    def b(own: float, full_on_ni: float) -> BuildRecords:
        return build(
            rec(NI, "random", 100, dac=own),
            rec(ALL, "random", 100, dac=0.5, dac_on={NI: full_on_ni}),
        )

    held = cl.scene_specific_beats_t_full_on_dac(b(0.8, 0.7))
    assert held.verdict == cl.HELD
    assert held.numbers == (
        "DAC(scene-specific) > DAC(T_full set) in 1/1 (cluster, method, size) triples; "
        "mean difference 0.100"
    )
    # judged on the cluster's scenes, not on T_full's own (0.5)
    assert cl.scene_specific_beats_t_full_on_dac(b(0.6, 0.7)).verdict == cl.NOT_HELD
    untested = cl.scene_specific_beats_t_full_on_dac(
        build(rec(NI, "random", 100, dac=0.8), rec(ALL, "random", 100, dac=0.5))
    )
    assert untested.verdict == cl.NOT_TESTED


# ---- RIDS vs the thresholded set (Tables 3 and 4) ----


@pytest.mark.parametrize(
    ("check", "tau"), [(cl.rids_vs_threshold_05, 0.5), (cl.rids_vs_threshold_02, 0.2)]
)
def test_rids_vs_the_thresholded_set(check: cl.ClaimCheck, tau: float) -> None:
    def b(lb_rids: float, dac_rids: float, t: float = tau) -> BuildRecords:
        return build(
            rec(ALL, "random-threshold", 1000, 0.70, 0.66, tau=t, size=850),
            rec(ALL, "rids", 1000, lb_rids, dac_rids, tau=t),
        )

    held = check(b(0.65, 0.66))
    assert held.verdict == cl.HELD
    assert held.claim == f"RIDS ({tau:g} m) keeps the thresholded set's DAC with a lower LB.minADE"
    assert ("Table 3" if tau == 0.5 else "Table 4") in held.reference
    assert held.numbers.startswith("lower LB.minADE in 1/1; DAC kept in 1/1")
    assert check(b(0.72, 0.66)).verdict == cl.NOT_HELD
    assert check(b(0.65, 0.65)).verdict == cl.NOT_HELD
    other = 0.2 if tau == 0.5 else 0.5
    assert check(b(0.65, 0.66, other)).verdict == cl.NOT_TESTED
