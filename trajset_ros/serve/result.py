"""The answer for one track state (:class:`AnchorResult`): kept anchor ids, scene, DAC."""

from __future__ import annotations

import array
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from trajset_ros.classify.scene_type import SceneResult
from trajset_ros.core.array_types import NDArrayFloat32
from trajset_ros.core.constants import NUM_FUTURE_STEPS
from trajset_ros.core.turns import KEY_ANY
from trajset_ros.dac.placement import place_set

NDArrayUInt32 = npt.NDArray[np.uint32]


@dataclass(frozen=True)
class AnchorResult:
    """The answer for one track state.

    Attributes:
        track_id: the track's id (clipped to ``TRACK_ID_MAX_CHARS`` when rejected).
        stamp_ns: the input's stamp.
        valid: whether ``anchors`` is an answer (False: rejected input, no anchors).
        reason: the reject cause (one of :data:`REJECT_CAUSES`) when not valid.
        scene_type: ``intersection``, ``non_intersection`` or ``unknown``.
        set_name: the served set's name (None when rejected).
        k_total: the served set's size K.
        anchor_ids: (M,) uint32 index of each kept anchor in its set (ascending).
        local_set: (K, 60, 2) float32 the served set in the actor frame (not a copy).
        pose: (x, y, yaw) the set is placed at.
        placed: whether the output frame is the map (anchors placed at ``pose``).
        frame_id: the output frame: the map frame, or ``<track id>/actor`` for ``actor``.
        dac: share of the placed set inside the drivable area (M / K unless a fallback;
            None: DAC off or rejected).
        dac_fallback: fewer than ``dac_min_kept`` anchors lay inside, and the served ones
            are those with the fewest points outside (``trajset_ros.dac.prune``).
        dac_mode: the case of the pruning rule that applied (one of
            ``trajset_ros.dac.modes.DAC_MODES``; "" when rejected).
        scene: the classifier's result (None when rejected before classification).
        map_id: the map the answer used.
        seconds: processing time of :meth:`AnchorService.answer`.
        cluster: the cluster picked for the scene (``ClusterScheme.cluster_of``, e.g.
            ``intersection_v05-10``; ``all`` for ``unknown``; "" when rejected).
        maneuver: the turns the goal lanes allow (``classify.maneuvers.goal_lane_key``) under
            a ``maneuver`` scheme, else ``slr`` (``core.turns.KEY_ANY``).
        xy: the kept anchors in the output frame as one ``array.array('f')`` of M * 60 * 2
            floats (row-major anchor, step, x/y), the buffer the messages carry; empty when
            rejected or not asked for (``AnchorService.answer(..., xy=False)``).
        cloud: the kept anchors' cloud points, ``array.array('B')`` of M * 60 * 16 bytes (x, y,
            z = 0 float32, anchor id uint32), when asked for (else None).
    """

    track_id: str
    stamp_ns: int
    valid: bool
    reason: str | None
    scene_type: str
    set_name: str | None
    k_total: int
    anchor_ids: NDArrayUInt32
    local_set: NDArrayFloat32
    pose: tuple[float, float, float]
    placed: bool
    frame_id: str
    dac: float | None
    scene: SceneResult | None
    map_id: str | None
    seconds: float
    cluster: str = ""
    maneuver: str = KEY_ANY
    dac_fallback: bool = False
    dac_mode: str = ""
    xy: array.array[float] = field(default_factory=lambda: array.array("f"))
    cloud: array.array[int] | None = None

    @property
    def k_kept(self) -> int:
        """Number of kept anchors M."""
        return int(self.anchor_ids.shape[0])

    @cached_property
    def anchors(self) -> NDArrayFloat32:
        """(M, 60, 2) float32 kept anchors in the output frame (a view of ``xy`` when filled).

        A result made without ``xy`` places the kept anchors here, with the same arithmetic
        (:func:`place_set`).
        """
        if self.k_kept == 0:
            return empty_anchors()[0]
        if len(self.xy) == self.k_kept * NUM_FUTURE_STEPS * 2:
            return np.frombuffer(self.xy, dtype=np.float32).reshape(-1, NUM_FUTURE_STEPS, 2)
        kept = self.local_set[self.anchor_ids]
        if not self.placed:
            return np.ascontiguousarray(kept)
        return place_set(kept, *self.pose)


def empty_anchors() -> tuple[NDArrayFloat32, NDArrayUInt32]:
    """(0, 60, 2) anchors and (0,) ids: what a rejected answer carries."""
    return (
        np.zeros((0, NUM_FUTURE_STEPS, 2), dtype=np.float32),
        np.zeros(0, dtype=np.uint32),
    )
