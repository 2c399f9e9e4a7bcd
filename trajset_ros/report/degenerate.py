"""Degenerate sets: sizes at which a build's in-sample figures say nothing (issue 14, item 1).

A set of K anchors drawn from a pool of N trajectories and evaluated on the same N queries
(the paper's in-sample LB.minADE) scores LB.minADE -> 0 as K -> N: a query's nearest anchor is
the query itself. Two marks, each with the numbers behind it:

- K is more than half of its pool (:data:`MAX_POOL_SHARE`);
- the set was evaluated on fewer than 2K queries (:data:`MIN_QUERIES_PER_ANCHOR`).

K is the set's actual size: that many queries are anchors themselves and score 0, so the
share of the pool that scores 0 is K / N (a CoverNet cover or a thresholded set smaller than
its nominal size is judged on what it holds). A build that recorded no pool size (older
builds) falls back to the number of queries of the set's own cluster, which was the pool
before held-out splits existed.
"""

from __future__ import annotations

from typing import Any, Final

from trajset_ros.report.records import IDENTITY_COLUMNS, BuildRecords, SetRecord
from trajset_ros.report.table_base import Table, size_label

# A set may hold at most this share of its pool.
MAX_POOL_SHARE: Final[float] = 0.5
# A set's own queries must number at least this many per nominal anchor.
MIN_QUERIES_PER_ANCHOR: Final[int] = 2
# The marker put beside a degenerate set's figures in the tables.
DEGENERATE_MARK: Final[str] = "†"


def degenerate_reason(r: SetRecord) -> str | None:
    """Why a set is degenerate, or None when it is not.

    Args:
        r: the set.

    Returns:
        The failed marks joined by ``"; "`` (e.g. ``"K=5000 > 0.5 of its pool (6120)"``),
        or None.
    """
    k = r.size
    reasons: list[str] = []
    pool = r.pool_size if r.pool_size is not None else r.num_queries
    if pool is not None and k > MAX_POOL_SHARE * pool:
        source = "pool" if r.pool_size is not None else "pool (= its queries)"
        reasons.append(f"K={k} > {MAX_POOL_SHARE:g} of its {source} ({pool})")
    n = r.num_queries
    if n is not None and n < MIN_QUERIES_PER_ANCHOR * k:
        reasons.append(f"{n} queries < {MIN_QUERIES_PER_ANCHOR}K ({MIN_QUERIES_PER_ANCHOR * k})")
    return "; ".join(reasons) or None


def is_degenerate(r: SetRecord | None) -> bool:
    """Whether a (possibly missing) set is degenerate."""
    return r is not None and degenerate_reason(r) is not None


def degenerate_sets(b: BuildRecords) -> dict[str, str]:
    """Set name -> why it is degenerate, for every degenerate set of the build."""
    out: dict[str, str] = {}
    for r in b.records:
        why = degenerate_reason(r)
        if why is not None:
            out[r.name] = why
    return out


def degenerate_table(b: BuildRecords) -> Table:
    """The degenerate sets of a build, one row each (empty when there are none)."""
    header = ["Set", "Cluster", "Method", "K (actual)", "Pool", "Queries", "Why"]
    csv_header = [*IDENTITY_COLUMNS, "num_queries", "reason"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    for r in b.records:
        why = degenerate_reason(r)
        if why is None:
            continue
        k = size_label(r.requested_size) + (f" ({r.size})" if r.size != r.requested_size else "")
        pool = "—" if r.pool_size is None else str(r.pool_size)
        nq = "—" if r.num_queries is None else str(r.num_queries)
        method = r.sampler + ("" if r.tau is None else f" {r.tau:g} m")
        rows.append([r.name, r.cluster, method, k, pool, nq, why])
        crows.append([*r.identity(), r.num_queries, why])
    notes = [
        f"{DEGENERATE_MARK} in the tables. A set is degenerate when its K (actual size) is "
        f"more than {MAX_POOL_SHARE:g} of its pool or it has fewer than "
        f"{MIN_QUERIES_PER_ANCHOR}K queries: its in-sample LB.minADE approaches 0 because the "
        "queries are the pool. Claims leave such sets out; a claim with nothing else to go on "
        "is undecided (degenerate).",
        f"{len(rows)} of {len(b.records)} sets are degenerate."
        if rows
        else "No set of this build is degenerate.",
    ]
    return Table("degenerate", "Degenerate sets", header, rows, csv_header, crows, notes)
