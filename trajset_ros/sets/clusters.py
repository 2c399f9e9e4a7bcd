"""The cluster scheme: the paper's clusters M_i as scene type x speed bin (SPEC 4, issue 17).

The paper formulates n clusters M_i of the futures; the ``paper`` scheme builds two (M_0
non-intersection, M_1 intersection, plus ``all``, T_full). The ``state`` scheme splits each
scene-type cluster by the focal track's speed at t=49 (``speed_at_current``; the node's
Odometry twist), with bins ``[0, e_1), [e_1, e_2), ..., [e_n, inf)``; the ``speed`` scheme
splits T_full by speed alone (every scene type, ``unknown`` included, is served its speed
bin's set). Cluster keys are file-name safe, e.g. ``intersection_v05-10`` or ``all_v05-10``; a
speed cluster's parent is its scene-type cluster (``all`` for the ``speed`` scheme), whose
parent is ``all``. A cluster with no set of the served size is served its parent's
(recursively), as recorded in the manifest.

Serve keys (the manifest's ``serve``) are the scene types (``unknown`` is served T_full under
``state``; a track without a finite speed is served its scene-type set) and the speed cluster
keys.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from trajset_ros.core.array_types import NDArrayInt
from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_OF_SCENE_TYPE,
    CLUSTERS,
    SCENE_TYPE_OF_CLUSTER,
)
from trajset_ros.core.errors import TrajsetError

SCHEME_STATE: Final[str] = "state"
SCHEME_SPEED: Final[str] = "speed"
SCHEME_PAPER: Final[str] = "paper"
SCHEMES: Final[tuple[str, ...]] = (SCHEME_STATE, SCHEME_SPEED, SCHEME_PAPER)
DEFAULT_SCHEME: Final[str] = SCHEME_SPEED
"""The builder's default, chosen on the tuning half of the real windows (bench/real_eval.py
``--part tuning``): speed bins alone beat scene type x speed bin there (docs/evaluate.md)."""
DEFAULT_SPEED_EDGES_MPS: Final[tuple[float, ...]] = (1.0, 5.0, 10.0, 15.0)
"""Inner edges of the default speed bins: 0-1, 1-5, 5-10, 10-15 and over 15 m/s."""
MAX_SPEED_BINS: Final[int] = 32


class ClusterSchemeError(TrajsetError):
    """Speed edges that do not make bins (not positive, finite and increasing)."""


def _edge_label(edge: float) -> str:
    return f"{edge:02g}"


@dataclass(frozen=True)
class ClusterScheme:
    """Scene type x speed bin clusters (no edges: the paper's two clusters).

    Attributes:
        speed_edges_mps: inner bin edges, strictly increasing, > 0 (m/s); empty = ``paper``.
        by_scene_type: split each scene-type cluster by speed (``state``); False splits T_full
            by speed alone (``speed``).
    """

    speed_edges_mps: tuple[float, ...] = DEFAULT_SPEED_EDGES_MPS
    by_scene_type: bool = True

    def __post_init__(self) -> None:
        edges = self.speed_edges_mps
        if len(edges) > MAX_SPEED_BINS or any(
            isinstance(e, bool) or not isinstance(e, int | float) or not math.isfinite(e)
            for e in edges
        ):
            raise ClusterSchemeError(
                f"--speed-bins: at most {MAX_SPEED_BINS} finite edges (m/s) needed, got {edges}"
            )
        if any(e <= 0.0 for e in edges) or any(b <= a for a, b in itertools.pairwise(edges)):
            raise ClusterSchemeError(
                f"--speed-bins: edges > 0 m/s in increasing order needed, got {list(edges)}"
            )
        object.__setattr__(self, "speed_edges_mps", tuple(float(e) for e in edges))

    @classmethod
    def paper(cls) -> ClusterScheme:
        """The paper's scheme: M_0, M_1 and ``all``."""
        return cls(())

    @classmethod
    def named(cls, name: str, speed_edges_mps: tuple[float, ...] | None = None) -> ClusterScheme:
        """The scheme ``state`` or ``speed`` (with the given or default edges) or ``paper``."""
        if name == SCHEME_PAPER:
            return cls.paper()
        if name not in (SCHEME_STATE, SCHEME_SPEED):
            raise ClusterSchemeError(f"--clusters: one of {list(SCHEMES)}, got {name!r}")
        edges = DEFAULT_SPEED_EDGES_MPS if speed_edges_mps is None else speed_edges_mps
        return cls(edges, by_scene_type=name == SCHEME_STATE)

    @property
    def name(self) -> str:
        """``paper`` without speed bins, else ``state`` or ``speed``."""
        if not self.speed_edges_mps:
            return SCHEME_PAPER
        return SCHEME_STATE if self.by_scene_type else SCHEME_SPEED

    @property
    def bin_labels(self) -> tuple[str, ...]:
        """Speed bin labels, e.g. ``v00-01`` ... ``v15-up`` (empty for ``paper``)."""
        e = self.speed_edges_mps
        if not e:
            return ()
        lows = (0.0, *e)
        highs = [_edge_label(h) for h in e] + ["up"]
        return tuple(f"v{_edge_label(lo)}-{hi}" for lo, hi in zip(lows, highs, strict=True))

    def speed_range(self, label: str) -> tuple[float, float]:
        """(low, high) m/s of a bin label (high ``inf`` for the last)."""
        i = self.bin_labels.index(label)
        lows, highs = (0.0, *self.speed_edges_mps), (*self.speed_edges_mps, math.inf)
        return lows[i], highs[i]

    def speed_bin(self, speed: float) -> str | None:
        """The bin label holding ``speed`` (lower edge inclusive; below 0: the first), or None.

        None for the ``paper`` scheme or a speed that is not finite.
        """
        if not self.speed_edges_mps or not math.isfinite(speed):
            return None
        i = int(np.searchsorted(np.asarray(self.speed_edges_mps), speed, side="right"))
        return self.bin_labels[i]

    @property
    def speed_clusters(self) -> tuple[str, ...]:
        """The speed cluster keys: scene type x speed bin, or ``all`` x bin (empty: ``paper``)."""
        if not self.by_scene_type:
            return tuple(f"{CLUSTER_ALL}_{b}" for b in self.bin_labels)
        return tuple(f"{c}_{b}" for c in CLUSTERS if c != CLUSTER_ALL for b in self.bin_labels)

    @property
    def clusters(self) -> tuple[str, ...]:
        """Every cluster built: :data:`CLUSTERS` (the paper's, in order), then the speed ones."""
        return (*CLUSTERS, *self.speed_clusters)

    @property
    def serve_keys(self) -> tuple[str, ...]:
        """Keys of the manifest's ``serve``: the scene types, then the speed clusters."""
        return (*CLUSTER_OF_SCENE_TYPE, *self.speed_clusters)

    def split(self, cluster: str) -> tuple[str, str | None]:
        """(scene-type cluster, speed bin label or None) of a cluster key.

        Raises:
            KeyError: not a cluster of this scheme.
        """
        if cluster in CLUSTERS:
            return cluster, None
        if cluster not in self.speed_clusters:
            raise KeyError(cluster)
        base, _, label = cluster.rpartition("_")
        return base, label

    def parent(self, cluster: str) -> str | None:
        """A speed cluster's scene-type cluster; M_0 / M_1's ``all``; None for ``all``."""
        base, label = self.split(cluster)
        if label is not None:
            return base
        return None if cluster == CLUSTER_ALL else CLUSTER_ALL

    def cluster_of(self, scene_type: str, speed: float) -> str:
        """The cluster of a scene (Algorithm 1's tag x speed bin).

        ``all`` for ``unknown`` (``state``); the scene-type cluster for a speed that is not finite
        or the ``paper`` scheme; else its speed cluster (``speed``: ``all_<bin>`` whatever the
        scene type).
        """
        base = CLUSTER_OF_SCENE_TYPE[scene_type] if self.by_scene_type else CLUSTER_ALL
        label = self.speed_bin(speed) if base != CLUSTER_ALL or not self.by_scene_type else None
        return base if label is None else f"{base}_{label}"

    def serve_key(self, scene_type: str, speed: float) -> str:
        """The ``serve`` key of a scene: its speed cluster, else its scene type."""
        cluster = self.cluster_of(scene_type, speed)
        return scene_type if cluster in CLUSTERS else cluster

    def rows_of(self, cluster: str, scene_types: Any, speeds: Any) -> NDArrayInt:
        """Row indices of a cluster's scenes among scenes of the given types and speeds (N,)."""
        types = np.asarray(scene_types)
        base, label = self.split(cluster)
        if base == CLUSTER_ALL and label is None:
            return np.arange(len(types), dtype=np.int64)
        ok = (
            types == SCENE_TYPE_OF_CLUSTER[base]
            if base != CLUSTER_ALL
            else np.ones(len(types), bool)
        )
        if label is not None:
            lo, hi = self.speed_range(label)
            v = np.asarray(speeds, dtype=np.float64)
            first = label == self.bin_labels[0]  # the first bin also holds speeds below 0
            ok &= np.isfinite(v) & ((v >= lo) | first) & (v < hi)
        return np.flatnonzero(ok).astype(np.int64)

    def to_dict(self) -> dict[str, Any]:
        """The manifest's record of the scheme: name, edges, each cluster's parent and range."""
        clusters: dict[str, Any] = {}
        for c in self.clusters:
            base, label = self.split(c)
            lo, hi = self.speed_range(label) if label is not None else (0.0, math.inf)
            clusters[c] = {
                "scene_type": SCENE_TYPE_OF_CLUSTER.get(base),
                "speed_mps": [lo, None if math.isinf(hi) else hi],
                "parent": self.parent(c),
            }
        return {
            "scheme": self.name,
            "speed_edges_mps": list(self.speed_edges_mps),
            "clusters": clusters,
        }

    @classmethod
    def from_dict(cls, doc: Any) -> ClusterScheme:
        """The scheme of a manifest record (no record: ``paper``, an old two-cluster manifest).

        Raises:
            ClusterSchemeError: a record that does not name a scheme.
        """
        if doc is None or doc == {}:
            return cls.paper()
        if not isinstance(doc, dict) or doc.get("scheme") not in SCHEMES:
            raise ClusterSchemeError(f"clusters: a record with a 'scheme' in {list(SCHEMES)}")
        edges = doc.get("speed_edges_mps", [])
        if not isinstance(edges, list):
            raise ClusterSchemeError("clusters.speed_edges_mps: a list of edges needed")
        if doc["scheme"] == SCHEME_PAPER:
            return cls.paper()
        return cls(tuple(edges), by_scene_type=doc["scheme"] == SCHEME_STATE)


def ancestors(scheme: ClusterScheme, cluster: str) -> tuple[str, ...]:
    """The cluster, then its parent, ... up to ``all``."""
    out = [cluster]
    parent = scheme.parent(cluster)
    while parent is not None:
        out.append(parent)
        parent = scheme.parent(parent)
    return tuple(out)
