"""The Ran-Samp seed protocol a build used, and its held-out split, in the report's words.

The paper (Experiments, "Evaluation of sets on T_full") reports the lowest of several random
draws: "we report the lowest value, as it exhibits a variance of ±2%". A build records per set
``protocol = {"random_seeds": N, "chosen_seed", "lb_min_ade_by_seed", "spread_pct"}``; a build
without it drew one seed. The held-out split is the manifest's ``info.build.holdout``.
"""

from __future__ import annotations

from typing import Any

from trajset_ros.report.records import BuildRecords
from trajset_ros.report.table_base import Table

PAPER_PROTOCOL = "the paper reports the lowest LB.minADE of several seeds (variance ±2%)"


def protocol_summary(b: BuildRecords) -> str:
    """One line: the seed protocol of the build's seeded sets (one seed, or best of N)."""
    seeded = [r for r in b.records if r.protocol]
    if not seeded:
        return (
            "Ran-Samp protocol: one seed per set (no protocol recorded: a build without "
            f"--random-seeds); {PAPER_PROTOCOL}."
        )
    ns = sorted({int(r.protocol.get("random_seeds", 1)) for r in seeded})
    spreads = [float(r.protocol["spread_pct"]) for r in seeded if "spread_pct" in r.protocol]
    if ns == [1]:
        return f"Ran-Samp protocol: one seed per set (--random-seeds 1); {PAPER_PROTOCOL}."
    spread = (
        f"; LB.minADE spread across seeds {min(spreads):.1f}-{max(spreads):.1f}% "
        f"(mean {sum(spreads) / len(spreads):.1f}%) over {len(spreads)} sets"
        if spreads
        else ""
    )
    n_text = "/".join(str(n) for n in ns)
    return (
        f"Ran-Samp protocol: best of {n_text} seeds per set (lowest in-sample LB.minADE, as "
        f"the paper does){spread}."
    )


def holdout_summary(b: BuildRecords) -> str:
    """One line: the held-out split (share, seed, scenes), or that there is none."""
    h = b.holdout_split
    if not h and not b.has_holdout():
        return "Held-out split: none (every figure is in-sample)."
    share = h.get("share")
    pct = "—" if share is None else f"{100.0 * float(share):g}%"
    scenes = h.get("scenes")
    if isinstance(scenes, dict):
        held = ", ".join(f"{c} {n}" for c, n in scenes.items())
    else:
        held = "—" if scenes is None else str(scenes)
    return (
        f"Held-out split: {pct} of each cluster's scenes (seed {h.get('seed', '—')}), kept "
        f"out of sampling; held-out scenes: {held}. Tables 1 and 2 show its LB.minADE beside "
        "the paper's in-sample column."
    )


def protocol_table(b: BuildRecords) -> Table:
    """Each set drawn with more than one seed: its seeds' LB.minADE and the one kept."""
    header = ["Set", "Seeds", "Chosen seed", "LB. minADE by seed", "Spread"]
    csv_header = ["name", "random_seeds", "chosen_seed", "lb_min_ade_by_seed", "spread_pct"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    for r in b.records:
        p = r.protocol
        if int(p.get("random_seeds", 1)) <= 1:
            continue
        by_seed = [float(v) for v in p.get("lb_min_ade_by_seed", [])]
        spread = p.get("spread_pct")
        rows.append(
            [
                r.name,
                str(p.get("random_seeds")),
                str(p.get("chosen_seed", "—")),
                ", ".join(f"{v:.3f}" for v in by_seed) or "—",
                "—" if spread is None else f"{float(spread):.1f}%",
            ]
        )
        crows.append([r.name, p.get("random_seeds"), p.get("chosen_seed"), by_seed, spread])
    return Table(
        "protocol",
        "Ran-Samp seeds per set",
        header,
        rows,
        csv_header,
        crows,
        [protocol_summary(b)],
    )
