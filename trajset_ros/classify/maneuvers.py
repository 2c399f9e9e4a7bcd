"""The maneuver key of Algorithm 1's goal lanes: the turns they allow (issue 23).

Algorithm 1 (line 7) finds the goal lanes L_goal reachable from the source lane within the
reach bound; the binary tag (lines 8-13) keeps only whether one of them is an intersection
lane. :func:`goal_lane_key` keeps more: each goal lane's turn is the signed heading change from
the focal heading at t=49 to the direction of the lane's last centerline segment
(``trajset_ros.core.turns``), and the scene's key is the set of those turns, with straight
always allowed (``s``, ``sl``, ``sr``, ``slr``). A scene without goal lanes (tag unknown) is
``slr``: nothing is ruled out.
"""

from __future__ import annotations

import math

import numpy as np

from trajset_ros.classify.lane_graph import LaneGraph
from trajset_ros.classify.scene_type import SceneResult
from trajset_ros.core.array_types import NDArrayInt
from trajset_ros.core.turns import (
    DEFAULT_TURN_DEG,
    KEY_ANY,
    TURN_LEFT,
    TURN_RIGHT,
    key_of_turns,
    turn_of_angle,
)


def goal_lane_key(
    graph: LaneGraph, result: SceneResult, heading: float, turn_deg: float = DEFAULT_TURN_DEG
) -> str:
    """The maneuver key of a classified scene: the turns its goal lanes allow.

    Args:
        graph: the lane graph the scene was classified on.
        result: Algorithm 1's result (its ``goal_lanes``).
        heading: focal heading at t=49 in radians (map frame).
        turn_deg: the turn threshold in degrees.

    Returns:
        ``s``, ``sl``, ``sr`` or ``slr`` (``slr`` when there is no goal lane).
    """
    if not result.goal_lanes or not math.isfinite(heading):
        return KEY_ANY
    index_of = graph.index_of
    lanes = np.array([index_of[g] for g in result.goal_lanes], dtype=np.int64)
    ends = _last_segment(graph, lanes)
    ends = ends[ends >= 0]
    if not len(ends):
        return KEY_ANY
    u = graph.seg_unit[ends]
    c, s = math.cos(heading), math.sin(heading)
    # signed angle from the heading to each lane end: atan2(cross, dot), already in (-pi, pi]
    delta = np.arctan2(c * u[:, 1] - s * u[:, 0], c * u[:, 0] + s * u[:, 1])
    turns = turn_of_angle(delta, turn_deg)
    return key_of_turns(bool((turns == TURN_LEFT).any()), bool((turns == TURN_RIGHT).any()))


def _last_segment(graph: LaneGraph, lanes: NDArrayInt) -> NDArrayInt:
    """(G,) index of each lane's last centerline segment (-1: none).

    Segments are stored lane by lane in centerline order (``LaneGraph.from_map``), so
    ``seg_lane`` is sorted and a binary search finds each lane's last one.
    """
    last = np.searchsorted(graph.seg_lane, lanes, side="right") - 1
    ok = (last >= 0) & (graph.seg_lane[np.maximum(last, 0)] == lanes)
    return np.where(ok, last, -1)
