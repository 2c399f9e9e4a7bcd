"""The figures of a build, read back from its set artifacts.

Every set file is verified against its checksum by :func:`trajset_ros.sets.artifacts.load_set`;
the report shows what the artifacts hold, nothing recomputed. The ``*_of`` functions
are the one way the report reads a displacement metric or a DAC off a (possibly missing) set,
and a :class:`Split` (:data:`IN_SAMPLE`, :data:`HELD_OUT`) names the queries a displacement
figure was read on: a table's label and a claim's verdict come from the split that read it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from trajset_ros.core.constants import CLUSTERS
from trajset_ros.sets import registry
from trajset_ros.sets.artifacts import TrajectorySet, load_manifest, load_set
from trajset_ros.sets.clusters import ClusterScheme

# (sampler, tau) method keys; tau None for samplers without a threshold.
MethodKey = tuple[str, float | None]
# The CSV columns of :meth:`SetRecord.identity`.
IDENTITY_COLUMNS: Final[tuple[str, ...]] = (
    "name",
    "cluster",
    "sampler",
    "tau",
    "requested_size",
    "size",
    "pool_size",
)


@dataclass(frozen=True)
class SetRecord:
    """The figures of one set artifact.

    Attributes:
        name: set name.
        cluster: ``non_intersection``, ``intersection``, ``all`` or a speed cluster.
        sampler: sampler name.
        tau: threshold (``random-threshold`` / ``rids``) or None.
        requested_size: the nominal k.
        size: the number of anchors in the file.
        lb: query cluster -> ``lb_min_ade``, ``lb_min_fde``, ``miss_rate``, ``num_queries``.
        dac: scene cluster -> ``mean``, ``se``, ``n_scenes``.
        pool_size: the number of trajectories the set was sampled from (None: not recorded).
        protocol: the Ran-Samp seed protocol (``random_seeds``, ``chosen_seed``,
            ``lb_min_ade_by_seed``, ``spread_pct``); empty when not recorded (one seed).
        holdout: query cluster -> the metrics of :attr:`lb` on the held-out split (empty:
            the build kept no scenes out).
        seed: the seed the set was drawn with (the metadata's ``seed``; None: not recorded).
    """

    name: str
    cluster: str
    sampler: str
    tau: float | None
    requested_size: int
    size: int
    lb: dict[str, dict[str, float]] = field(default_factory=dict)
    dac: dict[str, dict[str, float]] = field(default_factory=dict)
    pool_size: int | None = None
    protocol: dict[str, Any] = field(default_factory=dict)
    holdout: dict[str, dict[str, float]] = field(default_factory=dict)
    seed: int | None = None

    @property
    def method(self) -> MethodKey:
        """The (sampler, tau) key."""
        return (self.sampler, self.tau)

    def own_lb(self, key: str = "lb_min_ade") -> float | None:
        """A displacement metric on the set's own cluster's queries."""
        return lb_of(self, key=key)

    def identity(self) -> list[Any]:
        """The set's :data:`IDENTITY_COLUMNS` values (the first CSV cells of a per-set row)."""
        return [
            self.name,
            self.cluster,
            self.sampler,
            self.tau,
            self.requested_size,
            self.size,
            self.pool_size,
        ]

    @property
    def num_queries(self) -> int | None:
        """The number of queries of the set's own cluster it was evaluated on, if recorded."""
        n = self.lb.get(self.cluster, {}).get("num_queries")
        return None if n is None else int(n)


@dataclass(frozen=True)
class Split:
    """The queries a displacement figure is read on, and the label it carries.

    Attributes:
        name: the label (``in-sample``: the queries the set was sampled from, the paper's
            figure; ``held-out``: the build's held-out split, kept out of sampling).
        field: the :class:`SetRecord` field holding its figures (``lb`` or ``holdout``).
    """

    name: str
    field: str

    def metrics(self, r: SetRecord) -> dict[str, dict[str, float]]:
        """The set's figures on this split: query cluster -> metrics."""
        out: dict[str, dict[str, float]] = getattr(r, self.field)
        return out

    def label(self, title: str) -> str:
        """A column title with the split's name: ``LB. minADE in-sample``."""
        return f"{title} {self.name}"


IN_SAMPLE: Final[Split] = Split("in-sample", "lb")
HELD_OUT: Final[Split] = Split("held-out", "holdout")


def lb_of(
    r: SetRecord | None,
    queries: str | None = None,
    key: str = "lb_min_ade",
    split: Split = IN_SAMPLE,
) -> float | None:
    """A displacement metric of a set on a cluster's queries.

    Args:
        r: the set, or None (not built).
        queries: the query cluster; None: the set's own cluster.
        key: ``lb_min_ade``, ``lb_min_ade_se``, ``lb_min_fde`` or ``miss_rate``.
        split: :data:`IN_SAMPLE` (the paper's figure) or :data:`HELD_OUT`.

    Returns:
        The value, or None when the set, its evaluation on those queries or the key (an SE
        of an older build) is missing.
    """
    if r is None:
        return None
    m = split.metrics(r).get(queries or r.cluster)
    return None if m is None or key not in m else float(m[key])


def dac_label(held_out: bool) -> str:
    """The label of a build's DAC figures.

    The builder draws a cluster's DAC sample from all its kept scenes
    (``build.score_sets.dac_sample``): with a held-out split, in-sample and held-out scenes.
    """
    return "all scenes" if held_out else IN_SAMPLE.name


def holdout_lb_of(r: SetRecord | None, queries: str | None = None) -> float | None:
    """LB.minADE of a set on a cluster's held-out queries (None: not built or no split)."""
    return lb_of(r, queries, split=HELD_OUT)


def dac_of(r: SetRecord | None, scenes: str | None = None) -> tuple[float, float] | None:
    """The DAC of a set on a cluster's scenes.

    Args:
        r: the set, or None (not built).
        scenes: the scene cluster; None: the set's own cluster.

    Returns:
        (mean, standard error), or None when the set or its DAC on those scenes is missing.
    """
    if r is None:
        return None
    d = r.dac.get(scenes or r.cluster)
    return None if d is None else (float(d["mean"]), float(d["se"]))


def dac_mean_of(r: SetRecord | None, scenes: str | None = None) -> float | None:
    """The mean DAC of a set on a cluster's scenes (see :func:`dac_of`), or None."""
    d = dac_of(r, scenes)
    return None if d is None else d[0]


def _pool_size(meta: dict[str, Any]) -> int | None:
    """The set's pool size: top-level ``pool_size``, else the sampler's info (older builds)."""
    for doc in (meta, meta.get("sampler_info") or {}, meta.get("info") or {}):
        n = doc.get("pool_size") if isinstance(doc, dict) else None
        if isinstance(n, int | float) and not isinstance(n, bool):
            return int(n)
    return None


def record_from_set(s: TrajectorySet) -> SetRecord:
    """The :class:`SetRecord` of a loaded set artifact (fields a build lacks stay empty)."""
    meta = s.metadata
    params = meta.get("params", {})
    metrics = meta.get("metrics", {})
    tau = params.get("tau")
    protocol = meta.get("protocol")
    return SetRecord(
        name=s.name,
        cluster=str(meta.get("cluster")),
        sampler=str(meta.get("sampler")),
        tau=None if tau is None else float(tau),
        requested_size=int(
            params.get("requested_size")
            or meta.get("requested_size")
            or (meta.get("sampler_info") or {}).get("requested_size")
            or s.size
        ),
        size=s.size,
        lb={k: dict(v) for k, v in metrics.get("queries", {}).items()},
        dac={k: dict(v) for k, v in metrics.get("dac", {}).items()},
        pool_size=_pool_size(meta),
        protocol=dict(protocol) if isinstance(protocol, dict) else {},
        holdout={k: dict(v) for k, v in (metrics.get("holdout") or {}).items()},
        seed=None if meta.get("seed") is None else int(meta["seed"]),
    )


@dataclass
class BuildRecords:
    """All set records of a build, with look-ups by cluster, method and size.

    Attributes:
        records: one per set artifact.
        served: serve key -> the set it serves.
        serve: serve key -> the served set's name.
        info: the manifest's info (dataset counts, serve policy, ...).
        scheme: the build's cluster scheme (``paper`` for a two-cluster manifest).
        served_by: cluster -> the manifest's ``clusters.served_by`` entry (set, cluster,
            fallback reason); empty for a two-cluster manifest.
    """

    records: list[SetRecord]
    served: dict[str, TrajectorySet] = field(default_factory=dict)
    serve: dict[str, str] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    scheme: ClusterScheme = field(default_factory=ClusterScheme.paper)
    served_by: dict[str, dict[str, Any]] = field(default_factory=dict)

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

    def tau_near(self, tau: float) -> float | None:
        """The threshold present that equals ``tau`` up to rounding, if any."""
        return next((t for t in self.taus() if math.isclose(t, tau)), None)

    def clusters(self) -> list[str]:
        """Clusters with at least one set, in :data:`CLUSTERS` order."""
        return [c for c in CLUSTERS if any(r.cluster == c for r in self.records)]

    def methods(self) -> list[MethodKey]:
        """Methods present, in the sampler registry's order, then by tau."""
        order = {name: i for i, name in enumerate(registry.SAMPLERS)}
        keys = {r.method for r in self.records}
        return sorted(keys, key=lambda m: (order.get(m[0], len(order)), m[1] or 0.0))

    def has_holdout(self) -> bool:
        """Whether any set was evaluated on a held-out split."""
        return any(r.holdout for r in self.records)

    @property
    def holdout_split(self) -> dict[str, Any]:
        """The manifest's ``info.build.holdout`` (``share``, ``seed``, ``scenes``), or empty."""
        h = (self.info.get("build") or {}).get("holdout")
        return dict(h) if isinstance(h, dict) else {}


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
    served_by = manifest.clusters.get("served_by") if manifest.clusters else None
    return BuildRecords(
        records,
        manifest.load_served(),
        dict(manifest.serve),
        manifest.info,
        manifest.scheme,
        dict(served_by) if isinstance(served_by, dict) else {},
    )
