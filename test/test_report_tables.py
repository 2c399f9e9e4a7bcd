"""What the report's tables show for issue 14: actual beside nominal sizes, the held-out
column, degenerate marks, the seed protocol, the fidelity rows; records read from real set
files, old and new."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from test_report import ALL, INT, NI, build, rec

from trajset_ros.report import published_tables as pt
from trajset_ros.report.computed_tables import table1, table2, table_threshold
from trajset_ros.report.fidelity import fidelity_rows, fidelity_table
from trajset_ros.report.protocol import (
    broken_pairings,
    holdout_summary,
    pairing_summary,
    protocol_summary,
    protocol_table,
)
from trajset_ros.report.records import BuildRecords, record_from_set
from trajset_ros.sets.artifacts import load_set, save_set

PAPER = Path("/work/shared/paper")


def test_table1_shows_the_actual_size_beside_the_nominal_one() -> None:
    b = build(
        rec(ALL, "covernet", 1000, 0.5, 0.6, size=916),
        rec(ALL, "covernet", 1500, 0.45, 0.6),
    )
    md = table1(b).markdown()
    assert "| 1k (actual 916) |" in md and "| 1.5k |" in md
    row = next(r for r in table1(b).csv_rows if r[2] == 1000)
    assert row[3] == 916


def test_table2_shows_each_clusters_actual_size() -> None:
    b = build(
        rec(NI, "covernet", 1000, 0.5, 0.6, size=916),
        rec(INT, "covernet", 1000, 0.6, 0.5, size=980),
        rec(NI, "metric", 1000, 0.5, 0.6),
    )
    md = table2(b).markdown()
    assert "1k (actual M_0 916, M_1 980)" in md
    assert re.search(r"\| \*\*Metric Driven\*\* \| 1k \|", md)


def test_table_threshold_shows_a_short_rids_set() -> None:
    b = build(
        rec(ALL, "random-threshold", 1000, 0.7, 0.6, tau=0.2, size=850),
        rec(ALL, "rids", 1000, 0.6, 0.6, tau=0.2, size=990),
    )
    md = table_threshold(b, 0.2, "table4").markdown()
    assert "0.600 (actual 990)" in md and "| 850 |" in md


def test_degenerate_sets_are_marked_in_the_tables() -> None:
    b = build(
        rec(ALL, "metric", 1000, 0.0, 0.6, queries=1500),
        rec(ALL, "metric", 500, 0.3, 0.6, queries=1500),
    )
    md = table1(b).markdown()
    assert "0.000†" in md and "0.300 |" in md
    row = next(r for r in table1(b).csv_rows if r[2] == 1000)
    assert row[-1] == "K=1000 > 0.5 of its pool (= its queries) (1500)"


def test_held_out_column_beside_the_in_sample_one() -> None:
    with_split = build(
        rec(ALL, "metric", 1000, 0.40, 0.6, holdout=0.55),
        rec(NI, "metric", 1000, 0.35, 0.6, holdout=0.50),
    )
    t1 = table1(with_split)
    assert t1.header[2:] == [
        "LB. minADE in-sample (↓)",
        "LB. minADE held-out (↓)",
        "DAC all scenes (↑)",
    ]
    assert "| 0.400 | 0.550 |" in t1.markdown()
    assert t1.notes[0].startswith("Sets sampled from T_full's in-sample scenes (the held-out")
    t2 = table2(with_split)
    assert "Non-Intersection Set: LB. minADE held-out (↓)" in t2.header
    assert "Non-Intersection Set: LB. minADE w/ T_full in-sample (↓)" in t2.header
    assert "| 0.350 | 0.500 |" in t2.markdown()
    without = table1(build(rec(ALL, "metric", 1000, 0.40, 0.6)))
    assert without.header[2:] == ["LB. minADE in-sample (↓)", "DAC in-sample (↑)"]
    assert "No held-out split in this build: in-sample only." in without.notes
    assert without.notes[0].startswith("Sets sampled from T_full (all kept scenes)")
    t4 = table_threshold(with_split, 0.2, "table4")
    assert t4.header[2:] == [
        "Thresholded Set's LB. minADE in-sample (↓)",
        "LB. minADE w/ T_full in-sample (↓)",
        "DAC all scenes (↑)",
        "RIDS (LB. minADE) in-sample (↓)",
        "RIDS (DAC) all scenes (↑)",
    ]


def test_every_table_labels_every_displacement_and_dac_column() -> None:
    b = build(
        *[
            rec(c, m, 1000, 0.4, 0.6, holdout=0.5)
            for c in (ALL, NI, INT)
            for m in ("metric", "random")
        ],
        *[rec(c, "rids", 1000, 0.4, 0.6, tau=0.2, holdout=0.5) for c in (ALL, NI, INT)],
        *[rec(c, "random-threshold", 1000, 0.4, 0.6, tau=0.2, holdout=0.5) for c in (ALL, NI, INT)],
    )
    for t in (table1(b), table2(b), table_threshold(b, 0.2, "table4"), fidelity_table(b)):
        for h in t.header:
            if "LB. minADE" in h or "DAC" in h:
                assert re.search(r"in-sample|held-out|all scenes", h), (t.name, h)
    assert {r[3] for r in fidelity_table(b).rows} <= {"in-sample", "all scenes", "set size"}


def test_protocol_one_seed_best_of_n_and_not_recorded() -> None:
    old = protocol_summary(build(rec(ALL, "random", 1000, 0.7)))
    assert old.startswith("Ran-Samp protocol: one seed per set (no protocol recorded")
    one = protocol_summary(build(rec(ALL, "random", 1000, 0.7, protocol={"random_seeds": 1})))
    assert one.startswith("Ran-Samp protocol: one seed per set (--random-seeds 1)")
    p6 = {
        "random_seeds": 6,
        "chosen_seed": 17,
        "lb_min_ade_by_seed": [0.71, 0.70, 0.72, 0.715, 0.705, 0.7],
        "spread_pct": 2.5,
    }
    b = build(
        rec(ALL, "random", 1000, 0.7, protocol=p6),
        rec(NI, "random", 1000, 0.6, protocol={**p6, "spread_pct": 1.9}),
    )
    line = protocol_summary(b)
    assert line == (
        "Ran-Samp protocol: best of 6 seeds per set (lowest in-sample LB.minADE, as the paper "
        "does); LB.minADE spread across seeds 1.9-2.5% (mean 2.2%) over 2 sets."
    )
    t = protocol_table(b)
    assert t.rows[0][:4] == ["all-random-k1000", "6", "17", "this set"]
    assert t.rows[0][5] == "2.5%"
    shared = build(rec(ALL, "random", 1000, 0.7, protocol={**p6, "chosen_on": "random"}))
    assert "seeds per cluster and size, chosen on Ran-Samp and shared" in protocol_summary(shared)


def test_broken_pairings_name_the_sets_drawn_from_another_seed() -> None:
    paired = build(
        rec(NI, "random", 100, 0.7, seed=5),
        rec(NI, "random-threshold", 100, 0.7, tau=0.2, seed=5),
        rec(NI, "rids", 100, 0.7, tau=0.2, seed=5),
        rec(NI, "metric", 100, 0.5, seed=9),
    )
    assert broken_pairings(paired) == (1, [])
    assert pairing_summary(paired).endswith(
        "; 0 broken (a set drawn with another seed than its Ran-Samp set)."
    )
    broken = build(
        *paired.records,
        rec(INT, "random", 100, 0.7, seed=1),
        rec(INT, "rids", 100, 0.7, tau=0.2, seed=2),
    )
    assert broken_pairings(broken) == (
        2,
        ["intersection-rids-tau0.2-k100: seed 2, its Ran-Samp set's (intersection 100) 1"],
    )


def test_holdout_summary() -> None:
    assert holdout_summary(build()) == "Held-out split: none (every figure is in-sample)."
    b = BuildRecords(
        [rec(NI, "random", 100, 0.5, holdout=0.6)],
        info={"build": {"holdout": {"share": 0.2, "seed": 3, "scenes": {NI: 40, INT: 20}}}},
    )
    assert holdout_summary(b).startswith(
        "Held-out split: 20% of each cluster's scenes (seed 3), kept out of sampling; "
        "held-out scenes: non_intersection 40, intersection 20."
    )


def _save(tmp: Path, meta: dict[str, object], k: int = 4) -> BuildRecords:
    traj = np.zeros((k, 60, 2), np.float32)
    s = save_set(tmp / "s.npz", traj, {"name": "s", **meta})
    return BuildRecords([record_from_set(load_set(s.metadata.get("path", tmp / "s.npz")))])


def test_records_read_new_fields_and_old_builds(tmp_path: Path) -> None:
    base = {
        "cluster": NI,
        "sampler": "random",
        "params": {"requested_size": 5},
        "metrics": {"queries": {NI: {"lb_min_ade": 0.1, "num_queries": 9}}},
    }
    old = _save(tmp_path, {**base, "sampler_info": {"pool_size": 9}}).records[0]
    assert (old.pool_size, old.protocol, old.holdout, old.num_queries) == (9, {}, {}, 9)
    assert (old.requested_size, old.size) == (5, 4)
    new_meta = {
        **base,
        "pool_size": 12,
        "protocol": {"random_seeds": 3, "spread_pct": 2.0},
        "metrics": {
            "queries": {NI: {"lb_min_ade": 0.1, "num_queries": 9}},
            "holdout": {NI: {"lb_min_ade": 0.3, "num_queries": 3}},
        },
    }
    new = _save(tmp_path, new_meta).records[0]
    assert new.pool_size == 12 and new.protocol["random_seeds"] == 3
    assert new.holdout[NI]["lb_min_ade"] == 0.3
    bare = _save(tmp_path, {"cluster": NI, "sampler": "random"}).records[0]
    assert bare.pool_size is None and bare.num_queries is None and bare.requested_size == 4
    top = _save(tmp_path, {"cluster": NI, "sampler": "covernet", "requested_size": 6})
    assert top.records[0].requested_size == 6


def test_fidelity_rows_put_the_paper_beside_the_build() -> None:
    b = build(
        rec(ALL, "metric", 1000, 0.60, 0.50),
        rec(ALL, "random-threshold", 1000, 0.75, 0.66, tau=0.2, size=860),
        rec(NI, "rids", 2000, 0.58, 0.80, tau=0.2),
    )
    rows = {(f.table, f.row, f.column): f for f in fidelity_rows(b)}
    m = rows[("Table 1", "Metric Driven 1k", "LB. minADE")]
    assert (m.paper, m.measured, m.set_name) == (0.633, 0.60, "all-metric-k1000")
    after = rows[("Table 4", "1k", "After Threshold")]
    assert (after.paper, after.measured) == (854, 860)
    assert rows[("Table 2", "RIDS 2k", "Non-Intersection Set: DAC")].paper == 0.826
    # Only cells with a counterpart: no random set, no Ran-Samp cells.
    assert not any(r[1].startswith("Ran-Samp 1k") for r in rows)
    md = fidelity_table(b).markdown()
    # no pool recorded: no K/N, no comparability
    assert (
        "| Table 1 | Metric Driven 1k | LB. minADE | in-sample | 0.633 | 0.0050 | 0.600 | — "
        "| -0.033 |" in md
    )
    assert "| Table 4 | 1k | After Threshold | set size | 854 | 0.0050 | 860 | — | +6 |" in md


def test_fidelity_states_k_n_on_both_sides_and_reads_not_comparable() -> None:
    b = BuildRecords(
        [
            rec(ALL, "metric", 1000, 0.10, 0.50, pool=3200),  # K/N 0.31 vs 0.005: 62x
            rec(ALL, "random", 1000, 0.70, 0.60, pool=150_000),  # 0.0067 vs 0.005: comparable
            rec(NI, "metric", 1000, 0.40, 0.60, pool=2000),
        ],
        info={"dataset": {"scene_counts": {"clusters": {ALL: 4000, NI: 3000}}}},
    )
    rows = {(r[0], r[1], r[2]): r for r in fidelity_table(b).rows}
    m = rows[("Table 1", "Metric Driven 1k", "LB. minADE")]
    assert m[3:8] == ["in-sample", "0.633", "0.0050", "0.100", "0.312"]
    assert m[8] == "not comparable (K/N 62x apart; -0.533)"
    assert rows[("Table 1", "Ran-Samp 1k", "LB. minADE")][8] == "-0.071"
    # DAC is not read off the pool: its difference stands
    assert rows[("Table 1", "Metric Driven 1k", "DAC")][8] == "-0.025"
    # a cluster's paper pool is estimated from this build's share (3000 / 4000 of 199,489)
    ni = rows[("Table 2", "Metric Driven 1k", "Non-Intersection Set: LB. minADE")]
    assert ni[5] == f"~{1000 / (pt.PAPER_TFULL_SCENES * 0.75):.4f}"


def _latex_numbers(text: str, label: str) -> list[float]:
    """Every number of a LaTeX table's rows after its first midrule, size labels left out."""
    end = text.index(f"\\label{{{label}}}")
    start = text.rindex("\\begin{table", 0, end)
    body = text[start:end].split("\\midrule", 1)[1]
    nums: list[float] = []
    for line in body.splitlines():
        if "&" in line:
            line = re.sub(r"\b\d+(\.\d+)?k\b|\(\d+(\.\d+)?m\)", " ", line)
            nums += [float(x) for x in re.findall(r"\d+\.\d+|\d+", line)]
    return nums


@pytest.mark.skipif(not PAPER.is_dir(), reason="the paper's LaTeX is not on this machine")
def test_paper_tables_match_the_papers_latex() -> None:
    text = next(PAPER.glob("*.txt")).read_text()
    want1 = [v for k in pt.PAPER_SIZES for v in pt.TABLE1_METRIC[k]]
    for k in pt.PAPER_SIZES:
        lb, dac, after, lb_t, dac_t = pt.TABLE1_RANDOM[k]
        want1 += [after, lb, lb_t, dac, dac_t]
    assert _latex_numbers(text, "table:1") == want1
    want2: list[float] = []
    for sampler in ("metric", "random", "rids"):
        for k in pt.PAPER_SIZES:
            for c in (NI, INT):
                want2 += [v for v in pt.TABLE2[(sampler, c)][k] if v is not None]
    assert _latex_numbers(text, "table:Comparison_between_different_sets") == want2
    for tau, label in ((0.5, "table:ran_samp@0.5"), (0.2, "table:ran_samp@0.2")):
        want = [float(v) for k in pt.PAPER_SIZES for v in pt.TABLES_3_4[tau][k]]
        assert _latex_numbers(text, label) == want
