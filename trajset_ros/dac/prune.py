"""Pruning a placed set for DAC, with the node's ``min_kept`` fallback (SPEC section 4).

:func:`prune` is the one pruning rule, used by the serving core
(``serve.anchor_service.AnchorService.answer``) and by every pruned baseline of
``trajset evaluate`` (``evaluate.scoring.Scorer``):

1. keep the anchors whose T placed points all lie in ``area`` (the exact drivable area, grown
   by ``dac.margin_m`` when the map state was built: ``trajset_ros.dac.margin``);
2. when fewer than ``min_kept`` survive, serve instead the ``min(min_kept, K)`` anchors with
   the fewest placed points outside (ties: the lower index), flagged as a fallback. The
   surviving anchors have no point outside, so they are always among them.

``min_kept = 0`` is the strict rule: only surviving anchors, possibly none (the service then
answers invalid, ``no_compliant_anchor``: it never answers valid with zero anchors).

:func:`prune_place` is the same rule with the served anchors written into flat output buffers
in the same pass over the set (``trajset_ros.dac.pose_kernel.kept_at_pose``); the serving core
uses it, and the tests compare it with :func:`prune` followed by ``place_kept``.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat32
from trajset_ros.dac.exact import ExactDrivableArea, NDArrayInt32
from trajset_ros.dac.pose_kernel import (
    KeptAnchors,
    dac_mask_exact_at_pose,
    kept_at_pose,
    outside_counts_at_pose,
    place_kept,
)

NDArrayUInt32 = npt.NDArray[np.uint32]


@dataclass(frozen=True)
class Pruned:
    """The anchors served after pruning.

    Attributes:
        ids: (M,) uint32 ascending indices of the served anchors in the set.
        fallback: True when fewer than ``min_kept`` anchors lay inside and ``ids`` are the
            ``min_kept`` with the fewest points outside.
        compliant: how many anchors of the set lie inside (M when not a fallback).
    """

    ids: NDArrayUInt32
    fallback: bool
    compliant: int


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
    min_kept: int,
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
        min_kept: fewest anchors served (0: strict, no fallback).
        pool: helper threads to split the kernel over, or None.
        parts: number of chunks with a pool.

    Returns:
        The served anchors.
    """
    mask = dac_mask_exact_at_pose(area, local, x, y, yaw, arcs, pool=pool, parts=parts)
    return _served(area, local, x, y, yaw, arcs, min_kept, np.flatnonzero(mask), pool, parts)


def _served(
    area: ExactDrivableArea,
    local: NDArrayFloat,
    x: float,
    y: float,
    yaw: float,
    arcs: NDArrayFloat32 | None,
    min_kept: int,
    inside: npt.ArrayLike,
    pool: Executor | None,
    parts: int,
) -> Pruned:
    """Steps 1-2 of the module docstring, given the anchors found inside (ascending ids)."""
    ids = np.asarray(inside).astype(np.uint32, copy=False)
    n_inside = int(ids.size)
    if n_inside >= min(int(min_kept), int(local.shape[0])):
        return Pruned(ids=ids, fallback=False, compliant=n_inside)
    counts = outside_counts_at_pose(area, local, x, y, yaw, arcs, pool=pool, parts=parts)
    return Pruned(ids=fewest_outside(counts, min_kept), fallback=True, compliant=n_inside)


def prune_place(
    area: ExactDrivableArea,
    local: NDArrayFloat,
    x: float,
    y: float,
    yaw: float,
    arcs: NDArrayFloat32 | None,
    min_kept: int,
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
        min_kept: as :func:`prune`.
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
    pruned = _served(area, local, x, y, yaw, arcs, min_kept, kept.ids, pool, parts)
    if not pruned.fallback:
        return pruned, kept
    ids = pruned.ids
    return pruned, place_kept(local, ids, (x, y, yaw), place, cloud=cloud, pool=pool, parts=parts)
