"""The Ran-Samp seed protocol a build used, its pairings and its held-out split, in words.

The paper (Experiments, "Evaluation of sets on T_full") reports the lowest of several random
draws: "we report the lowest value, as it exhibits a variance of ±2%". A build records per set
``protocol = {"random_seeds": N, "chosen_seed", "chosen_on", "lb_min_ade_by_seed",
"spread_pct"}`` and its ``seed``; a build without it drew one seed. The seed is chosen on
Ran-Samp and shared by the thresholded and RIDS sets of the same cluster and size, so the
tables' pairings hold (:func:`broken_pairings` lists those that do not: builds before issue
26 chose per set). The held-out split is the manifest's ``info.build.holdout``.
"""

from __future__ import annotations

from typing import Any, Final

from trajset_ros.report.records import BuildRecords
from trajset_ros.report.table_base import Table, size_label

# The samplers whose sets of one cluster and size are drawn from one Ran-Samp draw.
PAIRED_SAMPLERS: Final[tuple[str, ...]] = ("random", "random-threshold", "rids")


def broken_pairings(b: BuildRecords) -> tuple[int, list[str]]:
    """The (cluster, size) pairings of Ran-Samp with its thresholded and RIDS sets.

    Returns:
        The number of (cluster, size) with Ran-Samp and at least one of the two built, and
        one line per set drawn with another seed than its Ran-Samp set (``name: seed S, its
        Ran-Samp set's seed R``); a set without a recorded seed counts as broken.
    """
    checked = 0
    broken: list[str] = []
    for c in b.clusters():
        for k in b.sizes():
            rnd = b.get(c, "random", k)
            others = [r for r in b.records if r.cluster == c and r.requested_size == k]
            others = [r for r in others if r.sampler in PAIRED_SAMPLERS[1:]]
            if rnd is None or not others:
                continue
            checked += 1
            for r in others:
                if rnd.seed is None or r.seed != rnd.seed:
                    broken.append(
                        f"{r.name}: seed {r.seed}, its Ran-Samp set's ({c} {size_label(k)}) "
                        f"{rnd.seed}"
                    )
    return checked, broken


def pairing_summary(b: BuildRecords) -> str:
    """One line: how many Ran-Samp pairings hold (every thresholded / RIDS set on its seed)."""
    checked, broken = broken_pairings(b)
    if not checked:
        return "Pairings: no Ran-Samp set with a thresholded or RIDS set of its size."
    head = (
        f"Pairings: {checked} (cluster, size) with Ran-Samp and its thresholded / RIDS sets; "
        f"{len(broken)} broken (a set drawn with another seed than its Ran-Samp set)"
    )
    return head + (
        ": " + "; ".join(broken[:5]) + (" ..." if len(broken) > 5 else "") if broken else "."
    )


PAPER_PROTOCOL = "the paper reports the lowest LB.minADE of several seeds (variance ±2%)"


def protocol_summary(b: BuildRecords) -> str:
    """One line: the seed protocol of the build's seeded sets (one seed, or best of N)."""
    seeded = [r for r in b.records if r.protocol and r.sampler in PAIRED_SAMPLERS]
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
    shared = all(r.protocol.get("chosen_on") == "random" for r in seeded if len(r.protocol) > 1)
    how = (
        "per cluster and size, chosen on Ran-Samp and shared by its thresholded and RIDS sets"
        if shared
        else "per set"
    )
    return (
        f"Ran-Samp protocol: best of {n_text} seeds {how} (lowest in-sample LB.minADE, as "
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
        "the paper's in-sample column, and the claims are decided on it (the in-sample "
        "verdict beside)."
    )


def protocol_table(b: BuildRecords) -> Table:
    """Each set drawn with more than one seed: its seeds' LB.minADE and the one kept."""
    header = ["Set", "Seeds", "Chosen seed", "Chosen on", "LB. minADE in-sample by seed"]
    header += ["Spread"]
    csv_header = ["name", "random_seeds", "chosen_seed", "chosen_on", "lb_min_ade_by_seed"]
    csv_header += ["spread_pct"]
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
                str(p.get("chosen_on", "this set")),
                ", ".join(f"{v:.3f}" for v in by_seed) or "—",
                "—" if spread is None else f"{float(spread):.1f}%",
            ]
        )
        crows.append(
            [
                r.name,
                p.get("random_seeds"),
                p.get("chosen_seed"),
                p.get("chosen_on"),
                by_seed,
                spread,
            ]
        )
    return Table(
        "protocol",
        "Ran-Samp seeds per set",
        header,
        rows,
        csv_header,
        crows,
        [protocol_summary(b), pairing_summary(b)],
    )
