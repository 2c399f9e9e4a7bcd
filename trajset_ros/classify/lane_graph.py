"""The directed lane graph of Algorithm 1, line 2 ("Construct a directed graph G from m").

Nodes are the lane segments usable by the actor (VEHICLE and BUS lanes for vehicles; BIKE lanes
never), edges follow ``successors``, and successor ids missing from the map crop are dropped
(SPEC section 3). Besides the networkx :class:`~networkx.DiGraph`, the graph keeps flat numpy
arrays of every centerline segment, so that the candidate search of Algorithm 1, lines 5-6 is
one vectorized pass, and a CSR successor table for the goal-lane search.

A graph is built once per map and cached by ``map_id`` (:func:`get_lane_graph`), so classifying
many tracks on one map does not rebuild it.
"""

from __future__ import annotations

import hashlib
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Final, Generic, TypeVar

import networkx as nx
import numpy as np

from trajset_ros.argoverse.vector_map import VEHICLE_LANE_TYPES, VectorMap
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat64, NDArrayInt

T = TypeVar("T")
GRAPH_CACHE_SIZE: Final[int] = 64
"""Number of lane graphs :func:`get_lane_graph` keeps (least recently used are dropped)."""
MIN_SEGMENT_LENGTH_M: Final[float] = 1e-9
"""Centerline segments shorter than this (repeated points) have no direction and are skipped."""


@dataclass(frozen=True)
class LaneGraph:
    """Directed graph of the actor's lanes, with arrays for the nearest-lane search.

    Lanes are numbered ``0..L-1`` in map order; ``lane_ids[k]`` is the AV2 id of lane ``k``.
    Centerline segment ``s`` runs from ``seg_start[s]`` to ``seg_start[s] + seg_vec[s]`` on lane
    ``seg_lane[s]``.

    Attributes:
        map_id: id of the map the graph was built from.
        graph: networkx DiGraph over AV2 lane ids; node attributes ``is_intersection``,
            ``lane_type`` and ``length`` (centerline length, metres).
        lane_ids: (L,) AV2 lane ids.
        is_intersection: (L,) whether each lane is an intersection lane.
        lane_length: (L,) centerline length of each lane in metres.
        seg_start: (S, 2) start point of every centerline segment.
        seg_vec: (S, 2) segment vector (end - start).
        seg_len2: (S,) squared segment length (segments shorter than
            ``MIN_SEGMENT_LENGTH_M``, from repeated centerline points, are left out).
        seg_unit: (S, 2) unit direction of each segment.
        seg_lane: (S,) lane index of each segment.
        seg_offset: (S,) centerline length from the lane start to the segment start.
        seg_xmin: (S,) bounding box of each segment (with ``seg_xmax``, ``seg_ymin``,
            ``seg_ymax``), contiguous, for the box prefilter of the candidate search.
        succ_indptr: (L + 1,) CSR row pointer of the successor table.
        succ_indices: (E,) successor lane indices (map order within a row).
        index_of: lane id -> lane index.
        dropped_successors: (lane id, successor id) pairs dropped: the successor is outside
            the map crop or not usable by the actor.
    """

    map_id: str
    graph: nx.DiGraph
    lane_ids: NDArrayInt
    is_intersection: NDArrayBool
    lane_length: NDArrayFloat64
    seg_start: NDArrayFloat64
    seg_vec: NDArrayFloat64
    seg_len2: NDArrayFloat64
    seg_unit: NDArrayFloat64
    seg_lane: NDArrayInt
    seg_offset: NDArrayFloat64
    seg_xmin: NDArrayFloat64
    seg_xmax: NDArrayFloat64
    seg_ymin: NDArrayFloat64
    seg_ymax: NDArrayFloat64
    succ_indptr: NDArrayInt
    succ_indices: NDArrayInt
    index_of: dict[int, int]
    dropped_successors: tuple[tuple[int, int], ...]
    _reachable: dict[int, tuple[int, ...]] = field(default_factory=dict, repr=False, compare=False)
    _goal_info: dict[int, tuple[tuple[int, ...], bool]] = field(
        default_factory=dict, repr=False, compare=False
    )

    @classmethod
    def from_map(
        cls, vector_map: VectorMap, lane_types: Iterable[str] = VEHICLE_LANE_TYPES
    ) -> LaneGraph:
        """Build the lane graph of a map (Algorithm 1, line 2).

        Args:
            vector_map: the parsed AV2 map.
            lane_types: lane types usable by the actor (default VEHICLE and BUS).

        Returns:
            The graph. A map without usable lanes gives an empty graph (L = 0, S = 0), which
            classifies every pose as unknown.
        """
        types = frozenset(lane_types)
        lanes = [ln for ln in vector_map.lanes.values() if ln.lane_type in types]
        index_of = {ln.id: k for k, ln in enumerate(lanes)}
        graph = nx.DiGraph()
        starts: list[NDArrayFloat64] = []
        vecs: list[NDArrayFloat64] = []
        seg_lane: list[NDArrayInt] = []
        offsets: list[NDArrayFloat64] = []
        lengths = np.zeros(len(lanes), dtype=np.float64)
        for k, ln in enumerate(lanes):
            pts = ln.centerline
            vec = np.diff(pts, axis=0)
            seg_length = np.hypot(vec[:, 0], vec[:, 1])
            lengths[k] = float(seg_length.sum())
            offset = np.concatenate([[0.0], np.cumsum(seg_length)[:-1]])
            keep = seg_length > MIN_SEGMENT_LENGTH_M  # repeated points have no direction
            starts.append(pts[:-1][keep])
            vecs.append(vec[keep])
            seg_lane.append(np.full(int(keep.sum()), k, dtype=np.int64))
            offsets.append(offset[keep])
            graph.add_node(
                ln.id,
                is_intersection=ln.is_intersection,
                lane_type=ln.lane_type,
                length=lengths[k],
            )
        indptr = np.zeros(len(lanes) + 1, dtype=np.int64)
        indices: list[int] = []
        dropped: list[tuple[int, int]] = []
        for k, ln in enumerate(lanes):
            for s in ln.successors:
                j = index_of.get(s)
                if j is None:
                    dropped.append((ln.id, s))
                    continue
                if not graph.has_edge(ln.id, s):
                    graph.add_edge(ln.id, s)
                    indices.append(j)
            indptr[k + 1] = len(indices)
        if lanes:
            seg_start = np.concatenate(starts)
            seg_vec = np.concatenate(vecs)
            seg_lane_arr = np.concatenate(seg_lane)
            seg_offset = np.concatenate(offsets)
        else:
            seg_start = np.zeros((0, 2))
            seg_vec = np.zeros((0, 2))
            seg_lane_arr = np.zeros(0, dtype=np.int64)
            seg_offset = np.zeros(0)
        seg_len2 = np.einsum("ij,ij->i", seg_vec, seg_vec)
        seg_unit = seg_vec / np.sqrt(seg_len2)[:, None]
        return cls(
            map_id=vector_map.map_id,
            graph=graph,
            lane_ids=np.array([ln.id for ln in lanes], dtype=np.int64),
            is_intersection=np.array([ln.is_intersection for ln in lanes], dtype=np.bool_),
            lane_length=lengths,
            seg_start=np.ascontiguousarray(seg_start, dtype=np.float64),
            seg_vec=np.ascontiguousarray(seg_vec, dtype=np.float64),
            seg_len2=seg_len2,
            seg_unit=seg_unit,
            seg_lane=seg_lane_arr,
            seg_offset=seg_offset,
            seg_xmin=np.minimum(seg_start[:, 0], seg_start[:, 0] + seg_vec[:, 0]),
            seg_xmax=np.maximum(seg_start[:, 0], seg_start[:, 0] + seg_vec[:, 0]),
            seg_ymin=np.minimum(seg_start[:, 1], seg_start[:, 1] + seg_vec[:, 1]),
            seg_ymax=np.maximum(seg_start[:, 1], seg_start[:, 1] + seg_vec[:, 1]),
            succ_indptr=indptr,
            succ_indices=np.array(indices, dtype=np.int64),
            index_of=index_of,
            dropped_successors=tuple(dropped),
        )

    @property
    def num_lanes(self) -> int:
        """Number of lanes (graph nodes)."""
        return len(self.lane_ids)

    def successors_of(self, k: int) -> NDArrayInt:
        """(d,) successor lane indices of lane index ``k``, in map order."""
        return self.succ_indices[self.succ_indptr[k] : self.succ_indptr[k + 1]]

    def reachable_from(self, k: int) -> tuple[int, ...]:
        """Lane indices reachable from lane index ``k`` by DFS (``k`` first; DFS preorder).

        Unbounded goal lanes of Algorithm 1, line 7. Iterative, with a visited set, so cycles
        terminate; the result is memoized per lane (the graph is immutable).

        Args:
            k: lane index (``index_of[lane_id]``).

        Returns:
            The reachable lane indices in DFS preorder, successors visited in map order (the
            order of ``networkx.dfs_preorder_nodes``).
        """
        cached = self._reachable.get(k)
        if cached is not None:
            return cached
        result = tuple(_dfs_preorder(k, self.succ_indptr, self.succ_indices))
        self._reachable[k] = result
        return result

    def reachable_ids(self, k: int) -> tuple[tuple[int, ...], bool]:
        """AV2 ids of :meth:`reachable_from` ``k`` and whether any is an intersection lane.

        Memoized: the unbounded goal lanes and tag of Algorithm 1, lines 7-13, for source ``k``.
        """
        info = self._goal_info.get(k)
        if info is None:
            order = list(self.reachable_from(k))
            info = (
                tuple(self.lane_ids[order].tolist()),
                bool(self.is_intersection[order].any()),
            )
            self._goal_info[k] = info
        return info


def _dfs_preorder(root: int, indptr: NDArrayInt, indices: NDArrayInt) -> list[int]:
    """DFS preorder from ``root`` over a CSR successor table (mark on visit, as networkx)."""
    order: list[int] = []
    visited: set[int] = set()
    stack: list[int] = [root]
    while stack:
        u = stack.pop()
        if u in visited:
            continue
        visited.add(u)
        order.append(u)
        succ = indices[indptr[u] : indptr[u + 1]].tolist()
        stack.extend(v for v in reversed(succ) if v not in visited)
    return order


def map_fingerprint(vector_map: VectorMap) -> str:
    """A digest of what the lane graph depends on (lane ids, types, flags, successors, points).

    Two maps with the same ``map_id`` but different lanes (a map edited in place, or maps
    built in memory without an id) get different fingerprints, so caches keyed by ``map_id``
    never serve a graph of another map.
    """
    h = hashlib.blake2b(vector_map.map_id.encode(), digest_size=16)
    for lane_id in sorted(vector_map.lanes):
        ln = vector_map.lanes[lane_id]
        h.update(f"|{lane_id}:{ln.lane_type}:{int(ln.is_intersection)}:{ln.successors}".encode())
        h.update(np.ascontiguousarray(ln.centerline).tobytes())
        h.update(np.ascontiguousarray(ln.left_boundary).tobytes())
        h.update(np.ascontiguousarray(ln.right_boundary).tobytes())
    return h.hexdigest()


class MapKeyedCache(Generic[T]):
    """A small LRU cache of values derived from a map, keyed by ``map_id``.

    A hit on the same :class:`VectorMap` object is a dictionary lookup; a different object
    with a cached ``map_id`` is checked against the cached map's :func:`map_fingerprint` and
    rebuilt when its content differs. Thread-safe.
    """

    def __init__(self, build: Callable[[VectorMap], T], size: int = GRAPH_CACHE_SIZE) -> None:
        self._build = build
        self._size = size
        self._items: OrderedDict[str, tuple[T, weakref.ref[VectorMap], str]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, vector_map: VectorMap) -> T:
        """The value for ``vector_map``, built on a miss."""
        key = vector_map.map_id
        with self._lock:
            item = self._items.get(key)
            if item is not None and item[1]() is vector_map:
                self._items.move_to_end(key)
                return item[0]
        fingerprint = map_fingerprint(vector_map)
        same = item is not None and item[2] == fingerprint
        value = item[0] if item is not None and same else self._build(vector_map)
        with self._lock:
            self._items[key] = (value, weakref.ref(vector_map), fingerprint)
            self._items.move_to_end(key)
            while len(self._items) > self._size:
                self._items.popitem(last=False)
        return value

    def clear(self) -> None:
        """Forget every cached value."""
        with self._lock:
            self._items.clear()


_GRAPHS: MapKeyedCache[LaneGraph] = MapKeyedCache(LaneGraph.from_map)


def get_lane_graph(vector_map: VectorMap) -> LaneGraph:
    """The lane graph of a map, built once and cached by ``map_id``.

    Repeated calls with the same map object cost a dictionary lookup. Another object with the
    same ``map_id`` and the same content (the same file parsed again) reuses the graph; one
    with different content gets its own graph (see :class:`MapKeyedCache`).

    Args:
        vector_map: the parsed map.

    Returns:
        The cached or freshly built :class:`LaneGraph`.
    """
    return _GRAPHS.get(vector_map)


def clear_lane_graph_cache() -> None:
    """Forget every cached lane graph."""
    _GRAPHS.clear()
