"""Pruning a placed set for DAC in real traffic: the node's rule (SPEC section 4).

:func:`prune` is the one pruning rule, used by the serving core
(``serve.anchor_service.AnchorService.answer``) and by every pruned baseline of
``trajset evaluate`` (``evaluate.scoring.Scorer``). With a :class:`PruneRule`:

1. where the agent stands: when ``off_road_unpruned`` is set and the pose lies outside
   ``area`` (parked in a lot, on a driveway or shoulder the map does not cover, off a crop),
   every anchor is served: the agent is never pruned as if it stood on the drivable area
   (``dac_mode`` ``off_road_unpruned``);
2. keep the anchors whose T placed points all lie in ``area`` (the exact drivable area, grown
   by ``dac.margin_m`` when the map state was built: ``trajset_ros.dac.margin``;
   ``strict`` / ``margin``), and with ``own_radius_m`` > 0 also every anchor that never leaves
   the agent's own region, the disc of that radius around its pose (``own_region`` when such
   an anchor was kept only by it: a standing or creeping car keeps its standing anchors);
3. when fewer than ``min_kept`` survive, serve instead the ``min(min_kept, K)`` anchors with
   the fewest placed points outside (ties: the lower index), flagged as a fallback
   (``fallback``). The surviving anchors have no point outside, so they are always among them.

``min_kept = 0`` with neither relaxation is the strict rule: only surviving anchors, possibly
none (the service then answers invalid, ``no_compliant_anchor``: never valid with zero anchors).

:func:`prune_place` is the same rule with the served anchors written into flat output buffers
in the same pass over the set (``trajset_ros.dac.pose_kernel.kept_at_pose``); the serving core
uses it, and the tests compare it with :func:`prune` followed by ``place_kept``.
"""

from __future__ import annotations

import math
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat32
from trajset_ros.core.errors import TrajsetError
from trajset_ros.dac.exact import ExactDrivableArea, NDArrayInt32
from trajset_ros.dac.modes import (
    DAC_MODE_FALLBACK,
    DAC_MODE_MARGIN,
    DAC_MODE_OFF_ROAD_UNPRUNED,
    DAC_MODE_OWN_REGION,
    DAC_MODE_STRICT,
)
from trajset_ros.dac.pose_kernel import (
    KeptAnchors,
    dac_mask_exact_at_pose,
    kept_at_pose,
    outside_counts_at_pose,
    place_kept,
)

NDArrayUInt32 = npt.NDArray[np.uint32]

MAX_OWN_RADIUS_M: Final[float] = 50.0
"""Largest own-region radius accepted (m)."""


class PruneRuleError(TrajsetError):
    """A pruning rule out of range; the message starts with the field's name."""


@dataclass(frozen=True)
class PruneRule:
    """The parameters of the rule (module docstring, steps 1-3).

    Attributes:
        min_kept: fewest anchors served (step 3; 0: no fallback).
        off_road_unpruned: serve every anchor to an agent standing outside the area (step 1).
        own_radius_m: radius of the agent's own region (step 2; 0: none), m.
        margin_m: the margin the area was grown by (names the ``strict`` / ``margin`` case).

    Raises:
        PruneRuleError: a field out of range (at construction).
    """

    min_kept: int = 0
    off_road_unpruned: bool = False
    own_radius_m: float = 0.0
    margin_m: float = 0.0

    def __post_init__(self) -> None:
        if int(self.min_kept) < 0:
            raise PruneRuleError(f"min_kept: expected >= 0, got {self.min_kept}")
        r = self.own_radius_m
        if not (math.isfinite(r) and 0.0 <= r <= MAX_OWN_RADIUS_M):
            raise PruneRuleError(
                f"own_radius_m: expected a value in [0, {MAX_OWN_RADIUS_M:g}] m, got {r}"
            )

    @property
    def area_mode(self) -> str:
        """``margin`` on a grown area, else ``strict`` (step 2 without the own region)."""
        return DAC_MODE_MARGIN if self.margin_m > 0.0 else DAC_MODE_STRICT


@dataclass(frozen=True)
class Pruned:
    """The anchors served after pruning.

    Attributes:
        ids: (M,) uint32 ascending indices of the served anchors in the set.
        fallback: True when fewer than ``min_kept`` anchors survived and ``ids`` are the
            ``min_kept`` with the fewest points outside.
        compliant: how many anchors of the set lie inside (M when neither a fallback nor
            kept by a relaxation).
        dac_mode: the case that applied (``trajset_ros.dac.modes``).
    """

    ids: NDArrayUInt32
    fallback: bool
    compliant: int
    dac_mode: str = DAC_MODE_STRICT


def set_reach(trajectories: NDArrayFloat) -> NDArrayFloat32:
    """Each anchor's reach: its largest distance from the actor-frame origin.

    Args:
        trajectories: (K, T, 2) a set in the actor frame.

    Returns:
        (K,) float32 ``max_t ||a_t||``, m (an anchor stays in the own region of radius r iff
        its reach is at most r: placement is rigid).
    """
    arr = np.asarray(trajectories, dtype=np.float64)
    out: NDArrayFloat32 = np.sqrt((arr**2).sum(axis=2).max(axis=1)).astype(np.float32)
    return out


def agent_on_area(area: ExactDrivableArea, x: float, y: float) -> bool:
    """Whether the agent's position lies in the area (step 1; the one exact test)."""
    return bool(area.contains(np.array([[x, y]], dtype=np.float64))[0])


def fewest_outside(counts: NDArrayInt32, n: int) -> NDArrayUInt32:
    """The ``n`` anchors with the fewest points outside (ties: lower index), ascending.

    Args:
        counts: (K,) off-road points per anchor.
        n: how many to pick (clipped to [0, K]).

    Returns:
        (min(n, K),) uint32 ascending indices.
    """
    order = np.argsort(np.asarray(counts), kind="stable")[: max(0, min(int(n), counts.shape[0]))]
    return np.sort(order).astype(np.uint32)


def prune(
    area: ExactDrivableArea,
    local: NDArrayFloat,
    x: float,
    y: float,
    yaw: float,
    arcs: NDArrayFloat32 | None,
    rule: PruneRule,
    reach: NDArrayFloat32 | None = None,
    pool: Executor | None = None,
    parts: int = 1,
) -> Pruned:
    """Prune an actor-frame set placed at a pose (module docstring).

    Args:
        area: the map state's drivable area (grown by the margin, if any).
        local: (K, T, 2) the set in the actor frame (finite).
        x: pose x.
        y: pose y.
        yaw: pose heading in radians.
        arcs: (K, T) ``arc_lengths`` of the set (None: computed here).
        rule: the rule's parameters.
        reach: (K,) :func:`set_reach` of the set (None: computed here when needed).
        pool: helper threads to split the kernel over, or None.
        parts: number of chunks with a pool.

    Returns:
        The served anchors.
    """
    mask = dac_mask_exact_at_pose(area, local, x, y, yaw, arcs, pool=pool, parts=parts)
    inside = np.flatnonzero(mask)
    return _served(area, local, (x, y, yaw), arcs, rule, inside, reach, pool, parts)


def _served(
    area: ExactDrivableArea,
    local: NDArrayFloat,
    pose: tuple[float, float, float],
    arcs: NDArrayFloat32 | None,
    rule: PruneRule,
    inside: npt.ArrayLike,
    reach: NDArrayFloat32 | None,
    pool: Executor | None,
    parts: int,
) -> Pruned:
    """Steps 1-3 of the module docstring, given the anchors found inside (ascending ids)."""
    ids = np.asarray(inside).astype(np.uint32, copy=False)
    k_total = int(local.shape[0])
    n_inside = int(ids.size)
    x, y, _ = pose
    if rule.off_road_unpruned and not agent_on_area(area, x, y):  # step 1
        every = np.arange(k_total, dtype=np.uint32)
        return Pruned(
            every, fallback=False, compliant=n_inside, dac_mode=DAC_MODE_OFF_ROAD_UNPRUNED
        )
    mode = rule.area_mode
    if rule.own_radius_m > 0.0:  # step 2: the own region
        r = set_reach(local) if reach is None else reach
        kept = np.zeros(k_total, dtype=bool)
        kept[ids] = True
        own = np.asarray(r) <= rule.own_radius_m
        if (own & ~kept).any():
            ids = np.flatnonzero(kept | own).astype(np.uint32)
            mode = DAC_MODE_OWN_REGION
    if ids.size >= min(int(rule.min_kept), k_total):
        return Pruned(ids=ids, fallback=False, compliant=n_inside, dac_mode=mode)
    counts = outside_counts_at_pose(area, local, *pose, arcs, pool=pool, parts=parts)  # step 3
    return Pruned(
        ids=fewest_outside(counts, rule.min_kept),
        fallback=True,
        compliant=n_inside,
        dac_mode=DAC_MODE_FALLBACK,
    )


def prune_place(
    area: ExactDrivableArea,
    local: NDArrayFloat,
    x: float,
    y: float,
    yaw: float,
    arcs: NDArrayFloat32 | None,
    rule: PruneRule,
    reach: NDArrayFloat32 | None = None,
    *,
    place: bool = True,
    cloud: bool = False,
    pool: Executor | None = None,
    parts: int = 1,
) -> tuple[Pruned, KeptAnchors]:
    """:func:`prune`, with the served anchors written into flat buffers in the same pass.

    Args:
        area: as :func:`prune`.
        local: as :func:`prune`.
        x: as :func:`prune`.
        y: as :func:`prune`.
        yaw: as :func:`prune`.
        arcs: as :func:`prune`.
        rule: as :func:`prune`.
        reach: as :func:`prune`.
        place: write the anchors in the map frame (placed at the pose), else the actor frame.
        cloud: also write the cloud points (``KeptAnchors.cloud``).
        pool: as :func:`prune`.
        parts: as :func:`prune`.

    Returns:
        What :func:`prune` returns, and the served anchors' buffers (``ids`` the same).
    """
    kept = kept_at_pose(
        area, local, x, y, yaw, arcs, place=place, cloud=cloud, pool=pool, parts=parts
    )
    pose = (x, y, yaw)
    pruned = _served(area, local, pose, arcs, rule, kept.ids, reach, pool, parts)
    if pruned.ids.size == kept.ids.size:  # the kernel's kept anchors are the served ones
        return pruned, kept
    ids = pruned.ids
    return pruned, place_kept(local, ids, pose, place, cloud=cloud, pool=pool, parts=parts)
