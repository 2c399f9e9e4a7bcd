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

The ``maneuver`` scheme (issue 23) splits each speed bin of ``speed`` further by the maneuver
key of Algorithm 1's goal lanes (``trajset_ros.classify.maneuvers``; turns: ``core.turns``):
``all_v05-10_s`` (the goal lanes allow straight only), ``_sl`` (straight or left), ``_sr``
(straight or right); a scene whose goal lanes allow both turns (``slr``), or without goal
lanes, is served its speed bin's set, the maneuver clusters' parent (the first bin, standing
tracks, is not split). A maneuver cluster's pool is its speed bin's futures whose own turn
(their end heading) the key allows.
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
from trajset_ros.core.errors import ArgumentError, TrajsetError
from trajset_ros.core.turns import (
    DEFAULT_TURN_DEG,
    KEY_ANY,
    KEY_LEFT,
    KEY_RIGHT,
    KEY_STRAIGHT,
    allowed_by,
    future_key,
)

SCHEME_STATE: Final[str] = "state"
SCHEME_SPEED: Final[str] = "speed"
SCHEME_PAPER: Final[str] = "paper"
SCHEME_MANEUVER: Final[str] = "maneuver"
SCHEMES: Final[tuple[str, ...]] = (SCHEME_STATE, SCHEME_SPEED, SCHEME_PAPER, SCHEME_MANEUVER)
DEFAULT_SCHEME: Final[str] = SCHEME_SPEED
"""The builder's default, chosen on the tuning half of the real windows (bench/real_eval.py
``--part tuning``): speed bins alone beat scene type x speed bin there (docs/evaluate.md)."""
DEFAULT_SPEED_EDGES_MPS: Final[tuple[float, ...]] = (1.0, 5.0, 10.0, 15.0)
"""Inner edges of the default speed bins: 0-1, 1-5, 5-10, 10-15 and over 15 m/s."""
MAX_SPEED_BINS: Final[int] = 32
SPLIT_KEYS: Final[tuple[str, ...]] = (KEY_STRAIGHT, KEY_LEFT, KEY_RIGHT)
"""Maneuver keys with their own clusters (``slr`` is the speed bin's own set)."""


class ClusterSchemeError(TrajsetError):
    """Speed edges that do not make bins (not positive, finite and increasing)."""


class ClusterSchemeFieldError(ArgumentError, ClusterSchemeError):
    """A scheme field out of range; ``field`` names it (``trajset build`` names its flag)."""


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
    by_maneuver: bool = False
    turn_deg: float = DEFAULT_TURN_DEG

    def __post_init__(self) -> None:
        edges = self.speed_edges_mps
        if len(edges) > MAX_SPEED_BINS or any(
            isinstance(e, bool) or not isinstance(e, int | float) or not math.isfinite(e)
            for e in edges
        ):
            raise ClusterSchemeFieldError(
                "speed_edges_mps",
                f"at most {MAX_SPEED_BINS} finite edges (m/s) needed, got {edges}",
            )
        if any(e <= 0.0 for e in edges) or any(b <= a for a, b in itertools.pairwise(edges)):
            raise ClusterSchemeFieldError(
                "speed_edges_mps", f"edges > 0 m/s in increasing order needed, got {list(edges)}"
            )
        object.__setattr__(self, "speed_edges_mps", tuple(float(e) for e in edges))
        if self.by_maneuver and (self.by_scene_type or not edges):
            raise ClusterSchemeError("maneuver clusters split the speed bins of T_full")
        t = self.turn_deg
        if isinstance(t, bool) or not isinstance(t, int | float) or not 0.0 < t < 90.0:
            raise ClusterSchemeFieldError("turn_deg", f"in (0, 90) degrees needed, got {t!r}")

    @classmethod
    def paper(cls) -> ClusterScheme:
        """The paper's scheme: M_0, M_1 and ``all``."""
        return cls(())

    @classmethod
    def named(cls, name: str, speed_edges_mps: tuple[float, ...] | None = None) -> ClusterScheme:
        """The scheme ``state`` or ``speed`` (with the given or default edges) or ``paper``."""
        if name == SCHEME_PAPER:
            return cls.paper()
        if name not in SCHEMES:
            raise ClusterSchemeFieldError("scheme", f"one of {list(SCHEMES)}, got {name!r}")
        edges = DEFAULT_SPEED_EDGES_MPS if speed_edges_mps is None else speed_edges_mps
        return cls(edges, by_scene_type=name == SCHEME_STATE, by_maneuver=name == SCHEME_MANEUVER)

    @property
    def name(self) -> str:
        """``paper`` without speed bins, else ``state``, ``speed`` or ``maneuver``."""
        if not self.speed_edges_mps:
            return SCHEME_PAPER
        if self.by_maneuver:
            return SCHEME_MANEUVER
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
        """The speed cluster keys: scene type x speed bin, or ``all`` x bin (empty: ``paper``).

        The ``maneuver`` scheme: ``all`` x bin, then each bin x maneuver key (parents first).
        """
        if not self.by_scene_type:
            bins = tuple(f"{CLUSTER_ALL}_{b}" for b in self.bin_labels)
            if self.by_maneuver:
                # the first bin (standing tracks) is not split: a standing future has no turn
                return (*bins, *(f"{c}_{m}" for c in bins[1:] for m in SPLIT_KEYS))
            return bins
        return tuple(f"{c}_{b}" for c in CLUSTERS if c != CLUSTER_ALL for b in self.bin_labels)

    def maneuver(self, cluster: str) -> str | None:
        """The maneuver key of a maneuver cluster (``s``, ``sl``, ``sr``), else None."""
        if not self.by_maneuver:
            return None
        head, _, key = cluster.rpartition("_")
        return key if key in SPLIT_KEYS and head in self.speed_clusters else None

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
        if self.maneuver(cluster) is not None:
            cluster = cluster.rpartition("_")[0]
        base, _, label = cluster.rpartition("_")
        return base, label

    def parent(self, cluster: str) -> str | None:
        """A speed cluster's scene-type cluster; M_0 / M_1's ``all``; None for ``all``.

        A maneuver cluster's parent is its speed bin's cluster.
        """
        base, label = self.split(cluster)
        if self.maneuver(cluster) is not None:
            return cluster.rpartition("_")[0]
        if label is not None:
            return base
        return None if cluster == CLUSTER_ALL else CLUSTER_ALL

    def cluster_of(self, scene_type: str, speed: float, maneuver: str = KEY_ANY) -> str:
        """The cluster of a scene (Algorithm 1's tag x speed bin, or speed bin x maneuver key).

        ``all`` for ``unknown`` (``state``); the scene-type cluster for a speed that is not finite
        or the ``paper`` scheme; else its speed cluster (``speed``: ``all_<bin>`` whatever the
        scene type; ``maneuver``: ``all_<bin>_<key>`` for a key of :data:`SPLIT_KEYS`).
        """
        base = CLUSTER_OF_SCENE_TYPE[scene_type] if self.by_scene_type else CLUSTER_ALL
        label = self.speed_bin(speed) if base != CLUSTER_ALL or not self.by_scene_type else None
        if label is None:
            return base
        if self.by_maneuver and maneuver in SPLIT_KEYS and label != self.bin_labels[0]:
            return f"{base}_{label}_{maneuver}"
        return f"{base}_{label}"

    def serve_key(self, scene_type: str, speed: float, maneuver: str = KEY_ANY) -> str:
        """The ``serve`` key of a scene: its speed cluster, else its scene type."""
        cluster = self.cluster_of(scene_type, speed, maneuver)
        return scene_type if cluster in CLUSTERS else cluster

    def future_maneuver(self, future_local: Any) -> str:
        """The maneuver key of a true future (T, 2) in the actor frame: the key's oracle."""
        return future_key(future_local, self.turn_deg) if self.by_maneuver else KEY_ANY

    def rows_of(self, cluster: str, scene_types: Any, speeds: Any, turns: Any = None) -> NDArrayInt:
        """Row indices of a cluster's scenes among scenes of the given types and speeds (N,).

        A maneuver cluster also needs each scene's future turn (``turns``, (N,),
        ``trajset_ros.classify.maneuvers.future_turns``).
        """
        types = np.asarray(scene_types)
        key = self.maneuver(cluster)
        if key is not None:
            if turns is None:
                raise ClusterSchemeError(f"cluster {cluster}: the futures' turns are needed")
            rows = self.rows_of(cluster.rpartition("_")[0], types, speeds)
            return rows[allowed_by(key, np.asarray(turns)[rows])]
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
                **({"maneuver": self.maneuver(c)} if self.maneuver(c) is not None else {}),
            }
        return {
            "scheme": self.name,
            "speed_edges_mps": list(self.speed_edges_mps),
            **({"turn_deg": self.turn_deg} if self.by_maneuver else {}),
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
        if doc["scheme"] == SCHEME_MANEUVER:
            turn = doc.get("turn_deg", DEFAULT_TURN_DEG)
            return cls(tuple(edges), by_scene_type=False, by_maneuver=True, turn_deg=turn)
        return cls(tuple(edges), by_scene_type=doc["scheme"] == SCHEME_STATE)


def ancestors(scheme: ClusterScheme, cluster: str) -> tuple[str, ...]:
    """The cluster, then its parent, ... up to ``all``."""
    out = [cluster]
    parent = scheme.parent(cluster)
    while parent is not None:
        out.append(parent)
        parent = scheme.parent(parent)
    return tuple(out)
