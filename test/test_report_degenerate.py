"""Degenerate sets (K/N and the measured held-out bias) and how verdicts leave them out, on
hand-built records: in-sample displacement comparisons only, never DAC, never held-out ones."""

from __future__ import annotations

import pytest
from test_report import INT, NI, SIZES, at_sizes, build, rec

from trajset_ros.report import claims as cl
from trajset_ros.report.degenerate import (
    MAX_HOLDOUT_RATIO,
    degenerate_reason,
    degenerate_table,
    holdout_ratio,
    is_degenerate,
)
from trajset_ros.report.records import HELD_OUT, IN_SAMPLE
from trajset_ros.report.verdicts import FAIL, PASS, TIE, Comparison, decide

# ---- degenerate sets: the two tests ----


def test_k_over_half_the_pool_is_the_cheap_first_test() -> None:
    assert degenerate_reason(rec(NI, "random", 1000, 0.5, pool=2000)) is None
    assert degenerate_reason(rec(NI, "random", 1000, 0.5, pool=1999)) == (
        "K=1000 > 0.5 of its pool (1999)"
    )
    # No pool recorded (an older build): the set's own queries were its pool.
    assert degenerate_reason(rec(NI, "random", 1000, 0.5, queries=1500)) == (
        "K=1000 > 0.5 of its pool (= its queries) (1500)"
    )
    # K is what the set holds: a 1k CoverNet cover of 600 anchors in a pool of 1500 is fine.
    assert not is_degenerate(rec(NI, "covernet", 1000, 0.5, size=600, pool=1500))
    assert not is_degenerate(None)
    assert degenerate_reason(rec(NI, "random", 1000, dac=0.5)) is None


def test_the_measured_bias_catches_a_set_the_k_n_test_passes() -> None:
    # The non_intersection-metric-k1000: K/N 0.45, 0.048 in sample, 0.272 held out.
    biased = rec(NI, "metric", 1000, 0.048, pool=2222, holdout=0.272)
    assert 1000 / 2222 < 0.5 and holdout_ratio(biased) > MAX_HOLDOUT_RATIO
    assert degenerate_reason(biased) == "held-out / in-sample LB.minADE 0.272 / 0.048 = 5.67 > 2"
    fine = rec(NI, "metric", 1000, 0.40, pool=2222, holdout=0.78)
    assert holdout_ratio(fine) == pytest.approx(1.95) and degenerate_reason(fine) is None
    assert MAX_HOLDOUT_RATIO == 2.0  # the K/N cut-off's own ratio, 1 / (1 - 0.5)
    both = rec(NI, "random", 1000, 0.0, pool=1200, holdout=0.3)
    assert degenerate_reason(both) == (
        "K=1000 > 0.5 of its pool (1200); held-out / in-sample LB.minADE 0.300 / 0.000 = inf > 2"
    )
    assert holdout_ratio(rec(NI, "random", 1000, 0.4)) is None  # no split: K/N alone


def test_degenerate_table_lists_the_marked_sets_with_k_n_and_ratio() -> None:
    t = degenerate_table(
        build(
            rec(NI, "covernet", 2000, 0.1, size=1200, pool=2000, holdout=0.12),
            rec(NI, "metric", 500, 0.3, pool=2000),
        )
    )
    assert [r[0] for r in t.rows] == ["non_intersection-covernet-k2000"]
    assert t.rows[0][3:7] == ["2k (1200)", "2000", "0.60", "1.20"]  # flagged by K/N alone
    assert t.notes[-1] == "1 of 2 sets are degenerate."
    assert degenerate_table(build()).notes[-1] == "No set of this build is degenerate."


# ---- comparisons and what decide leaves out ----


def test_comparison_outcomes_under_the_noise_rule() -> None:
    r = rec(NI, "random", 100, 0.5)
    assert Comparison(0.03, 0.01, (r,)).outcome == PASS
    assert Comparison(0.02, 0.01, (r,)).outcome == TIE
    assert Comparison(0.02, 0.01, (r,), ties_pass=True).outcome == PASS
    assert Comparison(-0.03, 0.01, (r,), ties_pass=True).outcome == FAIL
    assert Comparison(0.001, None, (r,)).outcome == PASS  # no SE recorded: no band


def test_decide_leaves_out_only_in_sample_displacement_comparisons() -> None:
    good = rec(NI, "random", 100, 0.5)
    bad = rec(NI, "metric", 100, 0.5, pool=150)
    lb = [Comparison(1.0, None, (good,))] * 4 + [Comparison(-1.0, None, (good, bad))]
    d = decide(lb, IN_SAMPLE)
    assert d.verdict == cl.HELD and len(d.kept) == 4 and len(d.left_out) == 1
    assert decide(lb, HELD_OUT).verdict == cl.NOT_HELD  # held-out figures are not biased by K/N
    dac = [Comparison(1.0, None, (good, bad), reads_lb=False)] * 4
    assert decide(dac, IN_SAMPLE).verdict == cl.HELD  # DAC is not read off the queries
    assert decide([Comparison(-1.0, None, (bad,))] * 4).verdict == cl.UNDECIDED
    assert decide([]).verdict == cl.NOT_TESTED


def test_a_claim_on_degenerate_sets_is_undecided_in_sample_and_decided_held_out() -> None:
    b = build(
        *at_sizes(NI, "metric", 0.5, pool=150, holdout=0.6),
        *at_sizes(NI, "random", 0.7, pool=150, holdout=0.8),
    )
    c = cl.metric_beats_random_on_lb(b)
    assert c.verdict == cl.UNDECIDED
    assert c.left_out.startswith("4 comparison(s) with degenerate sets left out (0 would fail)")
    assert "K=100 > 0.5 of its pool (150)" in c.left_out
    assert cl.metric_beats_random_on_lb(b, HELD_OUT).verdict == cl.HELD


def test_the_degenerate_filter_does_not_drop_dac_pairs() -> None:
    b = build(
        *at_sizes(INT, "metric", 0.5, 0.6, pool=150),
        *at_sizes(INT, "random", 0.7, 0.8, pool=150),
    )
    c = cl.random_beats_metric_on_dac(b)
    assert c.verdict == cl.HELD and c.left_out == ""
    assert c.numbers.startswith("Ran-Samp > metric in 4/4")


def test_a_failing_degenerate_pair_does_not_decide_a_claim_in_sample() -> None:
    c = cl.metric_beats_random_on_lb(
        build(
            *at_sizes(NI, "metric", 0.5),
            *at_sizes(NI, "random", 0.7),
            # a tie at LB 0: K = the whole cluster
            *[rec(INT, s, k, 0.0, queries=k) for s in ("metric", "random") for k in SIZES],
        )
    )
    assert c.verdict == cl.HELD and c.numbers.startswith("metric < Ran-Samp in 4/4")
    assert c.left_out.startswith("4 comparison(s) with degenerate sets left out (0 would fail)")
