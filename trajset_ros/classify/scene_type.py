"""Scene classification: the paper's Algorithm 1 as pinned by SPEC section 3.

``classify_scene`` tags one focal pose (position and heading at t=49) as intersection (1),
non-intersection (0) or unknown (None):

1. candidates (Algorithm 1, line 5): lanes whose centerline passes within ``search_radius_m``
   of the position and whose local direction (the centerline segment nearest to the position)
   is within ``heading_threshold_deg`` of the heading, tested as the dot product of the two
   unit vectors against cos(threshold);
2. source (line 6): the candidate with the smallest L1 distance between the position and its
   nearest centerline point;
3. goal lanes (line 7): every lane reachable by DFS over successor edges from the source (the
   source included) within the reach bound, travelled centerline length <= speed x 6 s + 10 m
   (SPEC default; ``goal_horizon_s=None``: unbounded, the paper's text), or from every
   candidate (``dfs_roots="all_candidates"``, the paper's wording "DFS on all the nodes in
   N_nearest");
4. tag (lines 8-13): 1 if any goal lane is an intersection lane, else 0; None (line 15) when
   there is no candidate.

Line 8-13 of the paper, read literally, return on the *first* goal lane ("for l in L_goal: if l
is in an intersection return 1 else return 0"); the text after it says "if any one of the lanes
l in L_goal is present in an intersection ... 1; otherwise 0". SPEC pins the "any" rule (the
default); ``tag_rule="first"`` gives the literal reading for comparison (with the source first
in DFS order, it is the source lane's own ``is_intersection``).

The settings and presets are in :mod:`trajset_ros.classify.settings`; the ground truth the
classifier is measured against in :mod:`trajset_ros.classify.ground_truth`.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from trajset_ros.classify.lane_graph import LaneGraph
from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.core.array_types import NDArrayFloat, NDArrayInt
from trajset_ros.core.constants import scene_type_name

REASON_NON_FINITE: Final[str] = "non_finite_pose"
REASON_NO_LANES: Final[str] = "no_actor_lanes"
REASON_NO_LANE_NEAR: Final[str] = "no_lane_within_radius"
REASON_NO_PARALLEL_LANE: Final[str] = "no_lane_within_heading_threshold"
REASONS: Final[tuple[str, ...]] = (
    REASON_NON_FINITE,
    REASON_NO_LANES,
    REASON_NO_LANE_NEAR,
    REASON_NO_PARALLEL_LANE,
)
"""Reason codes of an unknown (None) tag; ``SceneResult.reason`` starts with one of them."""

NEAREST_TIE_M: Final[float] = 1e-9  # equal-distance tolerance for the nearest segment


@dataclass(frozen=True)
class Candidate:
    """A candidate lane of Algorithm 1, line 5, with its evidence.

    Attributes:
        lane_id: AV2 lane id.
        distance_m: Euclidean distance from the position to the nearest centerline point.
        l1_distance_m: L1 distance to that point (the source criterion, line 6).
        angle_deg: angle between the heading and the nearest centerline segment.
        is_intersection: whether the lane is an intersection lane.
    """

    lane_id: int
    distance_m: float
    l1_distance_m: float
    angle_deg: float
    is_intersection: bool


@dataclass(frozen=True)
class SceneResult:
    """Outcome of Algorithm 1 for one focal pose.

    Attributes:
        tag: 1 (intersection), 0 (non-intersection) or None (unknown: no candidate lane).
        scene_type: ``intersection``, ``non_intersection`` or ``unknown``.
        source_lane: id of the source lane, or None.
        goal_lanes: ids of the goal lanes in DFS preorder (the source first).
        candidates: the candidate lanes, by increasing L1 distance.
        reason: why the tag is None (starts with a code of :data:`REASONS`), else None.
        goal_distance_bound_m: the travelled-distance bound used (None = unbounded).
    """

    tag: int | None
    scene_type: str
    source_lane: int | None
    goal_lanes: tuple[int, ...]
    candidates: tuple[Candidate, ...]
    reason: str | None
    goal_distance_bound_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-serializable dict."""
        return {
            "tag": self.tag,
            "scene_type": self.scene_type,
            "source_lane": self.source_lane,
            "goal_lanes": list(self.goal_lanes),
            "candidates": [
                {
                    "lane_id": c.lane_id,
                    "distance_m": round(c.distance_m, 4),
                    "l1_distance_m": round(c.l1_distance_m, 4),
                    "angle_deg": round(c.angle_deg, 3),
                    "is_intersection": c.is_intersection,
                }
                for c in self.candidates
            ],
            "reason": self.reason,
            "goal_distance_bound_m": self.goal_distance_bound_m,
        }


def _unknown(reason: str, candidates: tuple[Candidate, ...] = ()) -> SceneResult:
    return SceneResult(
        tag=None,
        scene_type=scene_type_name(None),
        source_lane=None,
        goal_lanes=(),
        candidates=candidates,
        reason=reason,
    )


@dataclass(frozen=True)
class _Nearest:
    """Per-lane nearest centerline point of the lanes within the search radius."""

    lanes: NDArrayInt  # (C,) lane indices
    dist: NDArrayFloat  # (C,) Euclidean distance
    l1: NDArrayFloat  # (C,) L1 distance
    cos: NDArrayFloat  # (C,) cos of the angle to the heading
    along: NDArrayFloat  # (C,) centerline length from the lane start to the nearest point


def _nearest_within(
    graph: LaneGraph, x: float, y: float, hx: float, hy: float, radius: float
) -> _Nearest:
    """Nearest centerline point of each lane within ``radius`` (one vectorized pass).

    Args:
        graph: the lane graph.
        x: position x.
        y: position y.
        hx: unit heading x.
        hy: unit heading y.
        radius: search radius in metres.

    Returns:
        Per lane within the radius: distance, L1 distance, heading cosine of the nearest
        segment, and the travelled length to the nearest point.
    """
    start = graph.seg_start
    # cheap box test first: only segments whose bounding box, grown by the radius, holds p
    near = graph.seg_xmin <= x + radius
    near &= graph.seg_xmax >= x - radius
    near &= graph.seg_ymin <= y + radius
    near &= graph.seg_ymax >= y - radius
    idx = np.flatnonzero(near)
    if len(idx) == 0:
        empty = np.zeros(0)
        return _Nearest(np.zeros(0, dtype=np.int64), empty, empty, empty, empty)
    p0 = start[idx]
    v = graph.seg_vec[idx]
    dx = x - p0[:, 0]
    dy = y - p0[:, 1]
    t = np.clip((dx * v[:, 0] + dy * v[:, 1]) / graph.seg_len2[idx], 0.0, 1.0)
    rx = dx - t * v[:, 0]
    ry = dy - t * v[:, 1]
    d2 = rx * rx + ry * ry
    inside = d2 <= radius * radius
    idx, t, rx, ry, d2 = idx[inside], t[inside], rx[inside], ry[inside], d2[inside]
    lanes = graph.seg_lane[idx]
    cos_all = graph.seg_unit[idx, 0] * hx + graph.seg_unit[idx, 1] * hy
    # Nearest segment per lane. Where several segments of a lane are equally near (the
    # position sits on a shared vertex), the "local direction" is ambiguous: take the segment
    # best aligned with the heading among those within NEAREST_TIE_M of the lane's minimum.
    order = np.lexsort((d2, lanes))
    lanes_sorted = lanes[order]
    first = np.ones(len(order), dtype=np.bool_)
    first[1:] = lanes_sorted[1:] != lanes_sorted[:-1]
    group = np.cumsum(first) - 1
    dmin = np.sqrt(d2[order[first]])[group]
    tied = order[np.sqrt(d2[order]) <= dmin + NEAREST_TIE_M]
    order2 = np.lexsort((-cos_all[tied], lanes[tied]))
    lanes_tied = lanes[tied][order2]
    first2 = np.ones(len(order2), dtype=np.bool_)
    first2[1:] = lanes_tied[1:] != lanes_tied[:-1]
    pick = tied[order2[first2]]
    seg = idx[pick]
    return _Nearest(
        lanes=lanes[pick],
        dist=np.sqrt(d2[pick]),
        l1=np.abs(rx[pick]) + np.abs(ry[pick]),
        cos=cos_all[pick],
        along=graph.seg_offset[seg] + t[pick] * np.sqrt(graph.seg_len2[seg]),
    )


def classify_scene(
    graph: LaneGraph,
    position: NDArrayFloat | tuple[float, float],
    heading: float,
    settings: ClassifierSettings | None = None,
    speed: float | None = None,
) -> SceneResult:
    """Tag a focal pose as intersection / non-intersection / unknown (Algorithm 1).

    Never raises on bad poses: a NaN or infinite position or heading, a map without actor
    lanes, or a pose far from every lane gives tag None with a reason.

    Args:
        graph: the map's lane graph (:func:`~trajset_ros.classify.lane_graph.get_lane_graph`).
        position: (2,) focal position at t=49 in the map frame.
        heading: focal heading at t=49 in radians.
        settings: classifier settings (default: ``ClassifierSettings()``, the SPEC's).
        speed: focal speed at t=49 in m/s, for the reach bound (``settings.goal_horizon_s``);
            None or non-finite: bounded as a standing vehicle
            (:meth:`~trajset_ros.classify.settings.ClassifierSettings.goal_distance_bound`).

    Returns:
        The tag and its evidence.
    """
    s = settings if settings is not None else _DEFAULT_SETTINGS
    try:
        x = float(position[0])
        y = float(position[1])
        h = float(heading)
    except (TypeError, ValueError, IndexError):
        return _unknown(f"{REASON_NON_FINITE}: position {position!r}, heading {heading!r}")
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(h)):
        return _unknown(f"{REASON_NON_FINITE}: position ({x}, {y}), heading {h}")
    if graph.num_lanes == 0 or len(graph.seg_start) == 0:
        return _unknown(f"{REASON_NO_LANES}: map {graph.map_id} has no lanes usable by the actor")
    hx, hy = math.cos(h), math.sin(h)
    # Algorithm 1, line 5: N_nearest = lanes near p whose local direction is parallel to FT
    near = _nearest_within(graph, x, y, hx, hy, s.search_radius_m)
    if len(near.lanes) == 0:
        return _unknown(f"{REASON_NO_LANE_NEAR}: no lane centerline within {s.search_radius_m} m")
    ok = near.cos >= s.cos_threshold - 1e-12
    if not ok.any():
        best = int(np.argmax(near.cos))
        angle = math.degrees(math.acos(max(-1.0, min(1.0, float(near.cos[best])))))
        return _unknown(
            f"{REASON_NO_PARALLEL_LANE}: {len(near.lanes)} lane(s) within "
            f"{s.search_radius_m} m, closest in direction {int(graph.lane_ids[near.lanes[best]])}"
            f" at {angle:.1f} deg > {s.heading_threshold_deg} deg"
        )
    sel = np.flatnonzero(ok)
    # Algorithm 1, line 6: the source is the candidate with the smallest L1 distance
    sel = sel[np.lexsort((near.lanes[sel], near.l1[sel]))]
    cand_lanes = near.lanes[sel].tolist()
    cand_dist = near.dist[sel].tolist()
    cand_l1 = near.l1[sel].tolist()
    cand_cos = np.clip(near.cos[sel], -1.0, 1.0)
    cand_angle = np.degrees(np.arccos(cand_cos)).tolist()
    cand_along = near.along[sel].tolist()
    lane_ids = graph.lane_ids
    inter = graph.is_intersection
    candidates = tuple(
        Candidate(
            lane_id=int(lane_ids[k]),
            distance_m=cand_dist[i],
            l1_distance_m=cand_l1[i],
            angle_deg=cand_angle[i],
            is_intersection=bool(inter[k]),
        )
        for i, k in enumerate(cand_lanes)
    )
    source = cand_lanes[0]
    # Algorithm 1, line 7: goal lanes by DFS from the source (or from every candidate)
    roots = cand_lanes if s.dfs_roots == "all_candidates" else [source]
    bound = s.goal_distance_bound(speed)
    if bound is None and len(roots) == 1:
        goal_ids, any_inter = graph.reachable_ids(source)  # memoized per source lane
    else:
        if bound is None:
            goals = _union_preorder(graph.reachable_from(k) for k in roots)
        else:
            along = cand_along if s.dfs_roots == "all_candidates" else cand_along[:1]
            goals = _bounded_goals(graph, roots, along, bound)
        goal_ids = tuple(lane_ids[list(goals)].tolist())
        any_inter = bool(inter[list(goals)].any())
    # Algorithm 1, lines 8-13: 1 if any goal lane is in an intersection, else 0
    # (tag_rule "first": the literal reading, the first goal lane, i.e. the source, decides)
    tag = int(bool(inter[source])) if s.tag_rule == "first" else int(any_inter)
    return SceneResult(
        tag=tag,
        scene_type=scene_type_name(tag),
        source_lane=int(lane_ids[source]),
        goal_lanes=goal_ids,
        candidates=candidates,
        reason=None,
        goal_distance_bound_m=bound,
    )


_DEFAULT_SETTINGS: Final[ClassifierSettings] = ClassifierSettings()


def _union_preorder(orders: Iterable[tuple[int, ...]]) -> tuple[int, ...]:
    """Concatenate DFS preorders, keeping the first occurrence of each lane."""
    out: list[int] = []
    seen: set[int] = set()
    for order in orders:
        for k in order:
            if k not in seen:
                seen.add(k)
                out.append(k)
    return tuple(out)


def goal_entry_distances(
    graph: LaneGraph, roots: list[int], along: list[float], bound: float
) -> dict[int, float]:
    """Shortest travelled centerline length from the position to the start of each lane.

    The bounded DFS of Algorithm 1, line 7: a root lane is entered at distance 0; the
    position lies ``along[i]`` metres into root ``i``, so its successors are entered at
    ``length - along``, and further lanes at the entry distance plus their predecessor's length.
    A lane is a goal lane when it can be entered within ``bound`` metres. Computed as Dijkstra
    (a plain DFS with a visited set could reach a lane first by a longer path and miss its
    successors); visited sets make cycles terminate.

    Args:
        graph: the lane graph.
        roots: (R,) root lane indices (the source, or every candidate).
        along: (R,) travelled length from each root's start to the position's projection.
        bound: the travelled-distance bound in metres.

    Returns:
        Lane index -> entry distance, for every lane enterable within the bound (roots at 0).
    """
    root_offset = dict(zip(roots, along, strict=True))
    lengths = graph.lane_length
    indptr, indices = graph.succ_indptr, graph.succ_indices
    dist: dict[int, float] = {}
    heap: list[tuple[float, int]] = [(0.0, k) for k in roots]
    heapq.heapify(heap)
    while heap:
        entry, u = heapq.heappop(heap)
        if u in dist:
            continue
        dist[u] = entry
        offset = root_offset.get(u, 0.0) if entry == 0.0 else 0.0
        leave = entry + max(0.0, float(lengths[u]) - offset)
        if leave > bound:
            continue
        for v in indices[indptr[u] : indptr[u + 1]].tolist():
            if v not in dist:
                heapq.heappush(heap, (leave, v))
    return dist


def _bounded_goals(
    graph: LaneGraph, roots: list[int], along: list[float], bound: float
) -> tuple[int, ...]:
    """Goal lanes within ``bound`` of travelled length, in DFS preorder from the roots."""
    within = goal_entry_distances(graph, roots, along, bound)
    out: list[int] = []
    seen: set[int] = set()
    indptr, indices = graph.succ_indptr, graph.succ_indices
    for r in roots:
        stack = [r]
        while stack:
            u = stack.pop()
            if u in seen:
                continue
            seen.add(u)
            out.append(u)
            succ = indices[indptr[u] : indptr[u + 1]].tolist()
            stack.extend(v for v in reversed(succ) if v in within and v not in seen)
    return tuple(out)
