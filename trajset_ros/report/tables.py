"""Paper-style report of a build: Tables 1-4, figures and a claims table (SPEC section 4).

Everything is read back from the set artifacts of a build folder (each set file is verified
against its checksum by :func:`trajset_ros.sets.artifacts.load_set`): the report shows what the
artifacts hold, nothing recomputed and nothing from elsewhere.

- Table 1: sets sampled from T_full (cluster ``all``) evaluated on T_full: Metric Driven and
  Ran-Samp with, in parentheses, the thresholded set (``random-threshold``) and its size, as in
  the paper; RIDS and CoverNet blocks follow when they were built.
- Table 2: scene-specific sets: per cluster (non-intersection M_0, intersection M_1)
  LB.minADE on the cluster's own queries, "LB.minADE w/ T_full" (the set of the same method
  and size sampled from T_full, evaluated on the cluster's queries) and DAC with its standard
  error.
- Tables 3 and 4: Ran-Samp at 0.5 m and 0.2 m (T_full): size after the threshold, the
  thresholded set's LB.minADE, "LB.minADE w/ T_full" (here: the plain random set of the
  nominal size, from which the threshold removed its near-duplicates), its DAC, and RIDS.
- Figures: each cluster's served set in the actor frame; DAC against set size per method;
  LB.minADE against set size per method.
- Claims: the paper's statements, each held / not held on this data with the numbers.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_INTERSECTION,
    CLUSTER_NON_INTERSECTION,
    CLUSTERS,
    SCENE_TYPES,
)
from trajset_ros.sets import registry
from trajset_ros.sets.artifacts import TrajectorySet, load_manifest, load_set

MISSING: Final[str] = "—"
CLUSTER_TITLES: Final[dict[str, str]] = {
    CLUSTER_NON_INTERSECTION: "Non-Intersection Set",
    CLUSTER_INTERSECTION: "Intersection Set",
    CLUSTER_ALL: "T_full",
}
# Share of a random set the 0.2 m threshold removes in the paper (Table 1: 1 - 4023/5000 etc.).
PAPER_REMOVED_SHARE: Final[float] = 0.15
REMOVED_SHARE_TOLERANCE: Final[float] = 0.05
RIDS_DAC_TOLERANCE: Final[float] = 0.02
# (sampler, tau) method keys in table order; tau None for samplers without a threshold.
MethodKey = tuple[str, float | None]


@dataclass(frozen=True)
class SetRecord:
    """The figures of one set artifact.

    Attributes:
        name: set name.
        cluster: ``non_intersection``, ``intersection`` or ``all``.
        sampler: sampler name.
        tau: threshold (``random-threshold`` / ``rids``) or None.
        requested_size: the nominal k.
        size: the number of anchors in the file.
        lb: query cluster -> ``lb_min_ade``, ``lb_min_fde``, ``miss_rate``, ``num_queries``.
        dac: scene cluster -> ``mean``, ``se``, ``n_scenes``.
    """

    name: str
    cluster: str
    sampler: str
    tau: float | None
    requested_size: int
    size: int
    lb: dict[str, dict[str, float]] = field(default_factory=dict)
    dac: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def method(self) -> MethodKey:
        """The (sampler, tau) key."""
        return (self.sampler, self.tau)

    def own_lb(self, key: str = "lb_min_ade") -> float | None:
        """A displacement metric on the set's own cluster's queries."""
        m = self.lb.get(self.cluster)
        return None if m is None else float(m[key])

    def own_dac(self) -> tuple[float, float] | None:
        """(mean, se) DAC on the set's own cluster's scenes."""
        d = self.dac.get(self.cluster)
        return None if d is None else (float(d["mean"]), float(d["se"]))


def record_from_set(s: TrajectorySet) -> SetRecord:
    """The :class:`SetRecord` of a loaded set artifact."""
    meta = s.metadata
    params = meta.get("params", {})
    metrics = meta.get("metrics", {})
    tau = params.get("tau")
    return SetRecord(
        name=s.name,
        cluster=str(meta.get("cluster")),
        sampler=str(meta.get("sampler")),
        tau=None if tau is None else float(tau),
        requested_size=int(params.get("requested_size", s.size)),
        size=s.size,
        lb={k: dict(v) for k, v in metrics.get("queries", {}).items()},
        dac={k: dict(v) for k, v in metrics.get("dac", {}).items()},
    )


@dataclass
class BuildRecords:
    """All set records of a build, with look-ups by cluster, method and size."""

    records: list[SetRecord]
    served: dict[str, TrajectorySet]
    serve: dict[str, str]
    info: dict[str, Any]

    def get(
        self, cluster: str, sampler: str, size: int, tau: float | None = None
    ) -> SetRecord | None:
        """The set of a cluster, sampler, nominal size and threshold, if built."""
        for r in self.records:
            if (r.cluster, r.sampler, r.requested_size) == (cluster, sampler, size) and (
                r.tau == tau or (tau is not None and r.tau is not None and math.isclose(r.tau, tau))
            ):
                return r
        return None

    def sizes(self) -> list[int]:
        """Nominal sizes present, ascending."""
        return sorted({r.requested_size for r in self.records})

    def taus(self) -> list[float]:
        """Thresholds present, ascending."""
        return sorted({r.tau for r in self.records if r.tau is not None})

    def methods(self) -> list[MethodKey]:
        """Methods present, in table order."""
        order = {"metric": 0, "random": 1, "random-threshold": 2, "rids": 3, "covernet": 4}
        keys = {r.method for r in self.records}
        return sorted(keys, key=lambda m: (order.get(m[0], 9), m[1] or 0.0))


def load_build(sets_dir: Path | str) -> BuildRecords:
    """Read every set of a build folder (verifying each file).

    Args:
        sets_dir: the folder with ``manifest.json``.

    Returns:
        The records, the served sets and the manifest's info.

    Raises:
        ArtifactError: a missing or corrupt manifest or set file.
    """
    manifest = load_manifest(sets_dir)
    records: list[SetRecord] = []
    for _name, entry in sorted(manifest.sets.items()):
        s = load_set(manifest.root / entry["file"])
        records.append(record_from_set(s))
    return BuildRecords(records, manifest.load_served(), dict(manifest.serve), manifest.info)


# --------------------------------------------------------------------------------------------
# Formatting.


def size_label(k: int) -> str:
    """The paper's size label: 1000 -> ``1k``, 1500 -> ``1.5k``, 50 -> ``50``."""
    return f"{k / 1000:g}k" if k >= 1000 and k % 100 == 0 else str(k)


def fmt(v: float | None, digits: int = 3) -> str:
    """A number with ``digits`` decimals, or the missing-value dash."""
    return MISSING if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def fmt_dac(d: tuple[float, float] | None) -> str:
    """DAC as ``mean ± se``."""
    return MISSING if d is None else f"{d[0]:.3f} ± {d[1]:.3f}"


def method_title(m: MethodKey) -> str:
    """Display name of a method, in the paper's words (from the sampler registry)."""
    return registry.method_title(*m)


@dataclass(frozen=True)
class Table:
    """A report table: a Markdown rendering and CSV rows (numbers unformatted).

    Attributes:
        name: file stem (``table1`` ...).
        title: caption.
        header: Markdown header cells.
        rows: Markdown rows.
        csv_header: CSV column names.
        csv_rows: CSV rows.
        notes: lines printed under the Markdown table.
    """

    name: str
    title: str
    header: list[str]
    rows: list[list[str]]
    csv_header: list[str]
    csv_rows: list[list[Any]]
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        """The table as GitHub Markdown."""
        out = [f"### {self.title}", ""]
        out.append("| " + " | ".join(self.header) + " |")
        out.append("|" + "|".join("---" for _ in self.header) + "|")
        out.extend("| " + " | ".join(r) + " |" for r in self.rows)
        if self.notes:
            out.append("")
            out.extend(self.notes)
        return "\n".join(out) + "\n"

    def csv(self) -> str:
        """The table as CSV (empty cells for missing values)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.csv_header)
        for r in self.csv_rows:
            w.writerow(["" if v is None else v for v in r])
        return buf.getvalue()


def _lb(r: SetRecord | None, q: str | None = None, key: str = "lb_min_ade") -> float | None:
    if r is None:
        return None
    m = r.lb.get(q or r.cluster)
    return None if m is None else float(m[key])


def _dac(r: SetRecord | None, c: str | None = None) -> tuple[float, float] | None:
    if r is None:
        return None
    d = r.dac.get(c or r.cluster)
    return None if d is None else (float(d["mean"]), float(d["se"]))


def _first(seq: Sequence[Any]) -> Any:
    return seq[0] if seq else None


# --------------------------------------------------------------------------------------------
# Tables.


def table1(b: BuildRecords) -> Table:
    """Table 1: sets from T_full on T_full (metric vs Ran-Samp with the thresholded set)."""
    header = ["Method", "Set Size", "LB. minADE (↓)", "DAC (↑)"]
    csv_header = ["method", "tau", "set_size", "size", "lb_min_ade", "dac", "dac_se"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    sizes = b.sizes()

    Row = tuple[int, SetRecord | None, SetRecord | None]

    def block(title: str, recs: Sequence[Row]) -> None:
        for i, (k, r, paren) in enumerate(recs):
            label = size_label(k)
            lb, dac = fmt(_lb(r)), fmt(_first(_dac(r) or ()))
            if paren is not None:
                label += f" *({paren.size})*"
                lb += f" *({fmt(_lb(paren))})*"
                dac += f" *({fmt(_first(_dac(paren) or ()))})*"
            rows.append([f"**{title}**" if i == len(recs) // 2 else "", label, lb, dac])

    for sampler in ("metric", "covernet"):
        recs: list[Row] = [(k, b.get(CLUSTER_ALL, sampler, k), None) for k in sizes]
        if any(r for _, r, _ in recs):
            block(method_title((sampler, None)), recs)
    for tau in b.taus() or [None]:  # type: ignore[list-item]
        recs = [
            (
                k,
                b.get(CLUSTER_ALL, "random", k),
                b.get(CLUSTER_ALL, "random-threshold", k, tau) if tau is not None else None,
            )
            for k in sizes
        ]
        if any(r or p for _, r, p in recs):
            block(method_title(("random", tau)), recs)
    for tau in b.taus():
        recs = [(k, b.get(CLUSTER_ALL, "rids", k, tau), None) for k in sizes]
        if any(r for _, r, _ in recs):
            block(method_title(("rids", tau)), recs)
    for r in sorted(
        (r for r in b.records if r.cluster == CLUSTER_ALL), key=lambda r: (r.method, r.size)
    ):
        d = _dac(r)
        crows.append([r.sampler, r.tau, r.requested_size, r.size, _lb(r), d and d[0], d and d[1]])
    notes = [
        "Sets sampled from T_full (all kept scenes), evaluated on T_full. In italics: the "
        "Ran-Samp set after the threshold, with its size, as in the paper's Table 1."
    ]
    return Table(
        "table1",
        "Table 1: sets from T_full (coverage-based vs random sampling)",
        header,
        rows,
        csv_header,
        crows,
        notes,
    )


def table2(b: BuildRecords) -> Table:
    """Table 2: scene-specific sets per cluster, with LB.minADE w/ T_full and DAC."""
    clusters = (CLUSTER_NON_INTERSECTION, CLUSTER_INTERSECTION)
    header = ["Method", "Set Size"]
    for c in clusters:
        t = CLUSTER_TITLES[c]
        header += [f"{t}: LB. minADE (↓)", f"{t}: LB. minADE w/ T_full (↓)", f"{t}: DAC (↑)"]
    csv_header = [
        "method",
        "tau",
        "set_size",
        "cluster",
        "size",
        "lb_min_ade",
        "lb_min_ade_w_tfull",
        "lb_min_fde",
        "miss_rate",
        "dac",
        "dac_se",
        "dac_scenes",
    ]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    tau0 = _first(b.taus())
    methods: list[MethodKey] = [("metric", None), ("random", None), ("rids", tau0)]
    methods += [m for m in b.methods() if m not in methods]
    for m in methods:
        sampler, tau = m
        block: list[list[str]] = []
        for k in b.sizes():
            cells = [size_label(k)]
            any_found = False
            for c in clusters:
                r = b.get(c, sampler, k, tau)
                t_full = b.get(CLUSTER_ALL, sampler, k, tau)
                any_found = any_found or r is not None
                cells += [fmt(_lb(r)), fmt(_lb(t_full, c)), fmt_dac(_dac(r))]
                if r is not None:
                    d = _dac(r)
                    dn = r.dac.get(c, {}).get("n_scenes")
                    crows.append(
                        [
                            sampler,
                            tau,
                            k,
                            c,
                            r.size,
                            _lb(r),
                            _lb(t_full, c),
                            _lb(r, key="lb_min_fde"),
                            _lb(r, key="miss_rate"),
                            d and d[0],
                            d and d[1],
                            dn,
                        ]
                    )
            if any_found:
                block.append(cells)
        for i, cells in enumerate(block):
            rows.append([f"**{method_title(m)}**" if i == len(block) // 2 else "", *cells])
    ni = b.info.get("dataset", {}).get("scene_counts", {}).get("clusters", {})
    notes = [
        "LB. minADE: the cluster's set on the cluster's own T_full (queries). LB. minADE w/ "
        "T_full: the set of the same method and size sampled from all scenes, on the same "
        "queries. DAC: mean ± standard error over a seeded sample of the cluster's scenes.",
        f"Scenes per cluster: {ni}" if ni else "",
    ]
    return Table(
        "table2",
        "Table 2: scene-specific sets (Algorithm 1 clusters)",
        header,
        rows,
        csv_header,
        crows,
        [n for n in notes if n],
    )


def table_threshold(b: BuildRecords, tau: float, name: str, cluster: str = CLUSTER_ALL) -> Table:
    """Tables 3 / 4: Ran-Samp at a threshold, with RIDS (sets from T_full)."""
    header = [
        "Set size",
        "After Threshold",
        "Thresholded Set's LB. minADE (↓)",
        "LB. minADE w/ T_full (↓)",
        "DAC (↑)",
        "RIDS (LB. minADE) (↓)",
        "RIDS (DAC) (↑)",
    ]
    csv_header = [
        "set_size",
        "after_threshold",
        "removed_share",
        "thresholded_lb_min_ade",
        "lb_min_ade_w_tfull",
        "thresholded_dac",
        "thresholded_dac_se",
        "rids_lb_min_ade",
        "rids_dac",
        "rids_dac_se",
        "random_dac",
    ]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    for k in b.sizes():
        rt = b.get(cluster, "random-threshold", k, tau)
        rids = b.get(cluster, "rids", k, tau)
        rnd = b.get(cluster, "random", k)
        if rt is None and rids is None:
            continue
        rows.append(
            [
                size_label(k),
                str(rt.size) if rt else MISSING,
                fmt(_lb(rt)),
                fmt(_lb(rnd)),
                fmt(_first(_dac(rt) or ())),
                fmt(_lb(rids)),
                fmt(_first(_dac(rids) or ())),
            ]
        )
        d_rt, d_rids, d_rnd = _dac(rt), _dac(rids), _dac(rnd)
        crows.append(
            [
                k,
                rt.size if rt else None,
                (1.0 - rt.size / k) if rt else None,
                _lb(rt),
                _lb(rnd),
                d_rt and d_rt[0],
                d_rt and d_rt[1],
                _lb(rids),
                d_rids and d_rids[0],
                d_rids and d_rids[1],
                d_rnd and d_rnd[0],
            ]
        )
    notes = [
        f"Sets from {CLUSTER_TITLES[cluster]}. After Threshold: anchors left of the random set "
        f"of the nominal size once one of every pair closer than {tau:g} m (ADE) is dropped. "
        "LB. minADE w/ T_full: the plain random set of the nominal size. RIDS refills the "
        "thresholded set to the nominal size."
    ]
    return Table(
        name,
        f"{'Table 3' if name == 'table3' else 'Table 4' if name == 'table4' else name}: "
        f"Ran-Samp @ threshold of {tau:g}",
        header,
        rows,
        csv_header,
        crows,
        notes,
    )


def metrics_table(b: BuildRecords) -> Table:
    """Every figure of every set (one row per set, query cluster and DAC cluster)."""
    csv_header = [
        "name",
        "cluster",
        "sampler",
        "tau",
        "requested_size",
        "size",
        "eval_cluster",
        "lb_min_ade",
        "lb_min_fde",
        "miss_rate",
        "num_queries",
        "dac",
        "dac_se",
        "dac_scenes",
    ]
    crows: list[list[Any]] = []
    for r in b.records:
        for c in CLUSTERS:
            m, d = r.lb.get(c), r.dac.get(c)
            if m is None and d is None:
                continue
            crows.append(
                [
                    r.name,
                    r.cluster,
                    r.sampler,
                    r.tau,
                    r.requested_size,
                    r.size,
                    c,
                    m and m["lb_min_ade"],
                    m and m["lb_min_fde"],
                    m and m["miss_rate"],
                    m and m.get("num_queries"),
                    d and d["mean"],
                    d and d["se"],
                    d and d["n_scenes"],
                ]
            )
    rows = [[fmt(v, 4) if isinstance(v, float) else str(v) for v in r] for r in crows]
    return Table("metrics", "All figures per set", csv_header, rows, csv_header, crows)


# --------------------------------------------------------------------------------------------
# Claims.


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims checked on this data.

    Attributes:
        claim: the statement.
        verdict: ``held``, ``not held`` or ``not tested``.
        numbers: the figures behind the verdict.
        criterion: how the verdict was decided.
    """

    claim: str
    verdict: str
    numbers: str
    criterion: str


def _pairs_verdict(flags: list[bool]) -> str:
    if not flags:
        return "not tested"
    return "held" if all(flags) else "not held"


def _frac(flags: list[bool]) -> str:
    return f"{sum(flags)}/{len(flags)}"


def claims(b: BuildRecords) -> list[Claim]:
    """Check the paper's claims on the build (see :class:`Claim`)."""
    out: list[Claim] = []
    sizes = b.sizes()
    clusters = [c for c in CLUSTERS if any(r.cluster == c for r in b.records)]
    size_methods = [m for m in b.methods() if m[0] != "covernet"]

    # 1. LB.minADE falls with size.
    flags: list[bool] = []
    mono: list[bool] = []
    examples: list[str] = []
    for c in clusters:
        for sampler, tau in size_methods:
            vals = [_lb(b.get(c, sampler, k, tau)) for k in sizes]
            series = [v for v in vals if v is not None]
            if len(series) < 2:
                continue
            flags.append(series[-1] < series[0])
            mono.append(all(y <= x for x, y in itertools.pairwise(series)))
            if sampler in ("metric", "random") and c == CLUSTER_ALL:
                examples.append(f"{sampler}: {series[0]:.3f} -> {series[-1]:.3f}")
    out.append(
        Claim(
            "LB.minADE falls with set size",
            _pairs_verdict(flags),
            f"largest < smallest size in {_frac(flags)} series (cluster x method); "
            f"monotone in {_frac(mono)}; T_full " + ("; ".join(examples) or MISSING),
            "every (cluster, method) series: LB.minADE at the largest size < at the smallest",
        )
    )

    # 2. metric beats random on LB.minADE.
    flags, diffs = [], []
    for c in clusters:
        for k in sizes:
            a, r = _lb(b.get(c, "metric", k)), _lb(b.get(c, "random", k))
            if a is not None and r is not None:
                flags.append(a < r)
                diffs.append(a - r)
    out.append(
        Claim(
            "metric-driven beats random on LB.minADE",
            _pairs_verdict(flags),
            f"metric < random in {_frac(flags)} (cluster, size) pairs; "
            f"mean difference {fmt(float(np.mean(diffs)) if diffs else None)} m",
            "every (cluster, size): LB.minADE(metric) < LB.minADE(random)",
        )
    )

    # 3. random beats metric on DAC.
    flags, diffs = [], []
    for c in clusters:
        for k in sizes:
            dm, dr = _dac(b.get(c, "metric", k)), _dac(b.get(c, "random", k))
            if dm is not None and dr is not None:
                flags.append(dr[0] > dm[0])
                diffs.append(dr[0] - dm[0])
    out.append(
        Claim(
            "random beats metric-driven on DAC",
            _pairs_verdict(flags),
            f"random > metric in {_frac(flags)} (cluster, size) pairs; "
            f"mean DAC difference {fmt(float(np.mean(diffs)) if diffs else None)}",
            "every (cluster, size): DAC(random) > DAC(metric)",
        )
    )

    # 4. 0.2 m threshold removes ~15% of a random set and raises DAC.
    tau02 = next((t for t in b.taus() if math.isclose(t, 0.2)), None)
    removed: list[float] = []
    flags = []
    if tau02 is not None:
        for k in sizes:
            rt = b.get(CLUSTER_ALL, "random-threshold", k, tau02)
            rnd = b.get(CLUSTER_ALL, "random", k)
            if rt is None or rnd is None:
                continue
            removed.append(1.0 - rt.size / rnd.size)
            d_rt, d_rnd = _dac(rt), _dac(rnd)
            if d_rt is not None and d_rnd is not None:
                flags.append(d_rt[0] >= d_rnd[0])
    if removed:
        mean_removed = float(np.mean(removed))
        ok = abs(mean_removed - PAPER_REMOVED_SHARE) <= REMOVED_SHARE_TOLERANCE and bool(flags)
        ok = ok and all(flags)
        verdict = "held" if ok else "not held"
        numbers = (
            f"removed {mean_removed:.1%} on average (per size "
            f"{', '.join(f'{x:.1%}' for x in removed)}); DAC raised in {_frac(flags)} sizes"
        )
    else:
        verdict, numbers = "not tested", "no random and random-threshold@0.2 sets from T_full"
    out.append(
        Claim(
            "the 0.2 m threshold removes about 15% of a random set and raises DAC",
            verdict,
            numbers,
            f"T_full sets: mean removed share within {PAPER_REMOVED_SHARE:.0%} ± "
            f"{REMOVED_SHARE_TOLERANCE:.0%} and DAC(thresholded) >= DAC(random) at every size",
        )
    )

    # 5. scene-specific sets beat T_full sets on their own scenes.
    flags, diffs = [], []
    for c in (CLUSTER_NON_INTERSECTION, CLUSTER_INTERSECTION):
        for sampler, tau in size_methods:
            for k in sizes:
                own = _lb(b.get(c, sampler, k, tau))
                full = _lb(b.get(CLUSTER_ALL, sampler, k, tau), c)
                if own is not None and full is not None:
                    flags.append(own < full)
                    diffs.append(own - full)
    out.append(
        Claim(
            "scene-specific sets beat sets from T_full on their own scenes",
            _pairs_verdict(flags),
            f"LB.minADE(scene-specific) < LB.minADE w/ T_full in {_frac(flags)} "
            f"(cluster, method, size) triples; mean difference "
            f"{fmt(float(np.mean(diffs)) if diffs else None)} m",
            "every (cluster, method, size): the cluster's set beats the T_full set of the same "
            "method and size on the cluster's queries",
        )
    )

    # 6. RIDS keeps Ran-Samp's DAC with lower LB.minADE.
    tau_r = tau02 if tau02 is not None else _first(b.taus())
    lb_flags, dac_flags = [], []
    for c in clusters:
        for k in sizes:
            rids, rnd = b.get(c, "rids", k, tau_r), b.get(c, "random", k)
            if rids is None or rnd is None:
                continue
            lr, ln = _lb(rids), _lb(rnd)
            dr, dn = _dac(rids), _dac(rnd)
            if lr is not None and ln is not None:
                lb_flags.append(lr < ln)
            if dr is not None and dn is not None:
                tol = max(RIDS_DAC_TOLERANCE, 2.0 * math.hypot(dr[1], dn[1]))
                dac_flags.append(dr[0] >= dn[0] - tol)
    verdict = "not tested"
    if lb_flags and dac_flags:
        verdict = "held" if all(lb_flags) and all(dac_flags) else "not held"
    out.append(
        Claim(
            f"RIDS ({fmt(tau_r, 1) if tau_r else MISSING} m) keeps Ran-Samp's DAC with a lower "
            "LB.minADE",
            verdict,
            f"LB.minADE(RIDS) < LB.minADE(Ran-Samp) in {_frac(lb_flags)}; DAC kept in "
            f"{_frac(dac_flags)} (cluster, size) pairs",
            f"every (cluster, size): lower LB.minADE, and DAC(RIDS) >= DAC(Ran-Samp) - "
            f"max({RIDS_DAC_TOLERANCE}, 2 SE)",
        )
    )

    # 7. intersection sets score worse than non-intersection sets.
    lb_flags, dac_flags = [], []
    for sampler, tau in size_methods:
        for k in sizes:
            ri = b.get(CLUSTER_INTERSECTION, sampler, k, tau)
            rn = b.get(CLUSTER_NON_INTERSECTION, sampler, k, tau)
            li, ln = _lb(ri), _lb(rn)
            di, dn = _dac(ri), _dac(rn)
            if li is not None and ln is not None:
                lb_flags.append(li > ln)
            if di is not None and dn is not None:
                dac_flags.append(di[0] < dn[0])
    verdict = "not tested"
    if lb_flags:
        verdict = "held" if all(lb_flags) and all(dac_flags) else "not held"
    out.append(
        Claim(
            "intersection sets score worse than non-intersection sets",
            verdict,
            f"higher LB.minADE in {_frac(lb_flags)}, lower DAC in {_frac(dac_flags)} "
            "(method, size) pairs",
            "every (method, size): LB.minADE(M_1) > LB.minADE(M_0) and DAC(M_1) < DAC(M_0)",
        )
    )
    return out


def claims_table(cs: list[Claim]) -> Table:
    """The claims as a table."""
    header = ["Claim", "On this data", "Numbers", "Criterion"]
    rows = [[c.claim, f"**{c.verdict}**", c.numbers, c.criterion] for c in cs]
    crows: list[list[Any]] = [[c.claim, c.verdict, c.numbers, c.criterion] for c in cs]
    return Table("claims", "The paper's claims on this data", header, rows, header, crows)


# --------------------------------------------------------------------------------------------
# Figures (matplotlib, Agg).


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_served_sets(b: BuildRecords, path: Path) -> Path:
    """Each scene type's served set drawn in the actor frame (the paper's Figure 1)."""
    plt = _pyplot()
    from matplotlib.collections import LineCollection

    fig, axes = plt.subplots(1, len(SCENE_TYPES), figsize=(5 * len(SCENE_TYPES), 5))
    for ax, scene_type in zip(np.atleast_1d(axes), SCENE_TYPES, strict=True):
        s = b.served[scene_type]
        traj = np.asarray(s.trajectories, dtype=np.float64)
        alpha = float(min(0.6, max(0.03, 60.0 / max(1, len(traj)))))
        ax.add_collection(
            LineCollection(list(traj), colors="tab:blue", linewidths=0.5, alpha=alpha)
        )
        ax.plot([0], [0], "r^", markersize=8)
        ax.set_title(f"{scene_type}: {s.name} (K={s.size})", fontsize=9)
        ax.set_xlabel("x (m, along heading at t=49)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.grid(alpha=0.3)
    fig.suptitle("Served anchor sets in the actor frame")
    fig.tight_layout()
    return _save_fig(fig, path)


def _figure_vs_size(
    b: BuildRecords,
    path: Path,
    value: Callable[[SetRecord], tuple[float, float] | None],
    ylabel: str,
    title: str,
) -> Path:
    plt = _pyplot()
    clusters = [c for c in CLUSTERS if any(r.cluster == c for r in b.records)]
    fig, axes = plt.subplots(1, len(clusters), figsize=(5 * len(clusters), 4), squeeze=False)
    for ax, c in zip(axes[0], clusters, strict=True):
        for m in b.methods():
            pts = []
            for k in b.sizes():
                r = b.get(c, m[0], k, m[1])
                v = value(r) if r is not None else None
                if v is not None:
                    pts.append((k, v[0], v[1]))
            if not pts:
                continue
            xs, ys, es = (np.array(t) for t in zip(*pts, strict=True))
            ax.errorbar(xs, ys, yerr=es, marker="o", capsize=3, label=method_title(m))
        ax.set_title(CLUSTER_TITLES[c])
        ax.set_xlabel("set size (nominal k)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return _save_fig(fig, path)


def figure_dac_vs_size(b: BuildRecords, path: Path) -> Path:
    """DAC (mean ± SE) against set size per method and cluster (the paper's Figure 3)."""
    return _figure_vs_size(b, path, _dac, "DAC (↑)", "DAC against set size")


def figure_lb_vs_size(b: BuildRecords, path: Path) -> Path:
    """LB.minADE against set size per method and cluster."""

    def v(r: SetRecord) -> tuple[float, float] | None:
        x = _lb(r)
        return None if x is None else (x, 0.0)

    return _figure_vs_size(b, path, v, "LB. minADE (m, ↓)", "LB. minADE against set size")


def _save_fig(fig: Any, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    _pyplot().close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


# --------------------------------------------------------------------------------------------
# Entry point.


def build_tables(b: BuildRecords) -> list[Table]:
    """Tables 1-4 (3: tau 0.5, 4: tau 0.2, others their own), the claims, all figures."""
    tables = [table1(b), table2(b)]
    for tau in b.taus():
        if math.isclose(tau, 0.5):
            name = "table3"
        elif math.isclose(tau, 0.2):
            name = "table4"
        else:
            name = f"table_ransamp_tau{tau:g}"
        tables.append(table_threshold(b, tau, name))
    tables.sort(key=lambda t: t.name)
    tables.append(claims_table(claims(b)))
    tables.append(metrics_table(b))
    return tables


def write_report(sets_dir: Path | str, out: Path | str) -> list[Path]:
    """Write the report of a build folder.

    Args:
        sets_dir: the build folder (``manifest.json`` and set files).
        out: the report folder (created).

    Returns:
        The files written: ``report.md``, one ``.md`` and ``.csv`` per table, the PNG figures.

    Raises:
        ArtifactError: a missing or corrupt manifest or set file.
    """
    b = load_build(sets_dir)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    tables = build_tables(b)
    for t in tables:
        for ext, text in ((".md", t.markdown()), (".csv", t.csv())):
            p = out_dir / f"{t.name}{ext}"
            atomic_write_bytes(p, text.encode())
            written.append(p)
    figs = [
        figure_served_sets(b, out_dir / "fig_served_sets.png"),
        figure_dac_vs_size(b, out_dir / "fig_dac_vs_size.png"),
        figure_lb_vs_size(b, out_dir / "fig_lb_min_ade_vs_size.png"),
    ]
    written.extend(figs)
    counts = b.info.get("dataset", {}).get("scene_counts", {})
    lines = [
        "# trajset build report",
        "",
        f"Build folder: `{Path(sets_dir)}`; sets: {len(b.records)}.",
        f"Scenes: {counts}" if counts else "",
        f"Served: {b.serve} ({b.info.get('serve_policy', '')})",
        "",
    ]
    for t in tables:
        if t.name != "metrics":
            lines.append(t.markdown())
    lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figs]
    report = out_dir / "report.md"
    atomic_write_bytes(report, ("\n".join(x for x in lines) + "\n").encode())
    written.insert(0, report)
    return written
