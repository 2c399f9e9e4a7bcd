"""The node's core, without ROS: classify one track, pick its set, place it, prune it for DAC.

:class:`AnchorService` holds the anchor sets served per scene type (loaded once from a
manifest) and the current map (:class:`MapState`: the parsed vector map, its lane graph, its
drivable-area raster and its extent, built completely before one reference is swapped, so an
answer never sees a half-built map). :meth:`AnchorService.answer` handles one focal-track state:

1. check the input (track id: ``serve.query.track_id_problem``; frame; finite pose; a map;
   the pose within the map's extent);
2. classify the scene on the cached lane graph (Algorithm 1, SPEC section 3);
3. pick the set served for the scene's cluster, ``ClusterScheme.cluster_of(scene_type, speed)``
   (scene type x speed bin of a ``state`` manifest; the scene type's set for a NaN speed or a
   two-cluster manifest; the fallback set sampled from T_full for ``unknown``);
4. place the set at the track's pose (``xy = local @ R(yaw).T + p``, SPEC section 2), and
5. keep the anchors whose 60 points all lie in the drivable area (the paper's DAC,
   ``DAC = (|T'| - n) / |T'|`` with n the off-road anchors), on the raster built once per map,
   its boundary cells decided exactly by the polygons (``trajset_ros.dac.exact``), grown by
   ``dac_margin_m``; fewer than ``dac_min_kept`` left: the fallback of ``trajset_ros.dac.prune``.
   Steps 4 and 5 are one kernel pass (``trajset_ros.dac.prune.prune_place``), which also writes
   the kept anchors in the output frame into the flat buffers the messages carry
   (``AnchorResult.xy``, and ``AnchorResult.cloud`` when asked for).

The node (``trajset_ros/ros/node.py``) and the latency benchmark use it; it never raises on a bad
track state: a rejected input comes back as an :class:`AnchorResult` with ``valid`` False, a
``reason`` and no anchors. Maps are built by ``serve.map_state`` (limits, refusals), off the
answering thread with ``serve.map_builder.MapBuilder``; the node's input queue is
``serve.track_queue.LatestPerTrack`` (docs/serving.md).
"""

from __future__ import annotations

import array
import math
import time
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.classify.maneuvers import goal_lane_key
from trajset_ros.classify.scene_type import classify_scene
from trajset_ros.core.array_types import NDArrayFloat32
from trajset_ros.core.constants import SCENE_UNKNOWN
from trajset_ros.core.errors import ArgumentError
from trajset_ros.core.kernel_threads import kernel_pool
from trajset_ros.core.turns import KEY_ANY
from trajset_ros.dac.exact import ExactDrivableArea
from trajset_ros.dac.modes import DAC_MODE_OFF
from trajset_ros.dac.placement import place_set
from trajset_ros.dac.pose_kernel import KeptAnchors, arc_lengths, place_kept
from trajset_ros.dac.prune import PruneRule, prune, prune_place, set_reach
from trajset_ros.dac.raster import DrivableAreaRaster
from trajset_ros.serve.causes import (
    REJECT_BAD_STAMP,
    REJECT_NAN_POSE,
    REJECT_NO_COMPLIANT_ANCHOR,
    REJECT_NO_MAP,
    REJECT_OFF_MAP,
    REJECT_WRONG_FRAME,
)
from trajset_ros.serve.map_state import MapState, build_map_state, parse_map_json
from trajset_ros.serve.query import (
    TrackQuery,
    actor_frame_id,
    shown_track_id,
    track_id_problem,
)
from trajset_ros.serve.result import AnchorResult, empty_anchors
from trajset_ros.serve.settings import (
    OUTPUT_FRAME_MAP,
    ServiceSettings,
)
from trajset_ros.sets.artifacts import TrajectorySet, load_manifest
from trajset_ros.sets.clusters import ClusterScheme


class AnchorService:
    """Loaded sets + current map -> anchors for one track (see the module docstring).

    Args:
        sets: serve key -> the set served for it (``intersection``, ``non_intersection``,
            ``unknown`` and the scheme's speed clusters); as returned by
            ``Manifest.load_served``.
        settings: how to answer.
        scheme: the manifest's cluster scheme (default: the paper's two clusters).

    Raises:
        ValueError: a serve key without a set.
    """

    def __init__(
        self,
        sets: Mapping[str, TrajectorySet],
        settings: ServiceSettings,
        scheme: ClusterScheme | None = None,
    ) -> None:
        self.scheme = ClusterScheme.paper() if scheme is None else scheme
        missing = [t for t in self.scheme.serve_keys if t not in sets]
        if missing:
            raise ArgumentError("sets", f"no set for serve keys {missing}")
        self.sets: dict[str, TrajectorySet] = {t: sets[t] for t in self.scheme.serve_keys}
        # Cumulative length along each anchor, for the DAC kernel's clearance skips.
        self.arcs: dict[str, NDArrayFloat32] = {
            t: arc_lengths(s.trajectories) for t, s in self.sets.items()
        }
        # Each anchor's largest distance from the pose, for the rule's own region.
        self.reach: dict[str, NDArrayFloat32] = {
            t: set_reach(s.trajectories) for t, s in self.sets.items()
        }
        self.settings = settings
        # Helper threads of the split kernel passes (None with kernel_threads 1).
        self.pool: ThreadPoolExecutor | None = kernel_pool(settings.kernel_threads)
        self._map: MapState | None = None

    def close(self) -> None:
        """Stop the helper threads (the service still answers, on the calling thread)."""
        pool, self.pool = self.pool, None
        if pool is not None:
            pool.shutdown(wait=True)

    @classmethod
    def from_manifest(cls, path: Path | str, settings: ServiceSettings) -> AnchorService:
        """Load the served sets of a manifest (a folder or its ``manifest.json``).

        Raises:
            ArtifactError: a missing, corrupt or mismatching manifest or set file.
        """
        manifest = load_manifest(path)
        return cls(manifest.load_served(), settings, manifest.scheme)

    def warm_up(self) -> None:
        """Load the compiled kernels (numba cache) on a tiny map, so the first answer is fast."""
        square = np.array([[-50.0, -50.0], [50.0, -50.0], [50.0, 50.0], [-50.0, 50.0]])
        area = ExactDrivableArea.from_polygons(
            [square], DrivableAreaRaster.from_polygons([square], 1.0)
        )
        local = self.sets[SCENE_UNKNOWN].trajectories[:2]
        prune_place(
            area, local, 0.0, 0.0, 0.0, self.arcs[SCENE_UNKNOWN][:2], PruneRule(1), cloud=True
        )
        place_set(local, 0.0, 0.0, 0.0)

    @property
    def map_state(self) -> MapState | None:
        """The map in force (None before the first good map)."""
        return self._map

    def build_map_state(
        self, vector_map: VectorMap, superseded: Callable[[], bool] | None = None
    ) -> MapState:
        """Check a map and build its lane graph, raster and extent (does not install it).

        Args:
            vector_map: the parsed map.
            superseded: asked between build stages (``serve.map_state.build_map_state``).

        Raises:
            MapRejectedError: the map breaks a limit of ``serve.map_state`` (no or zero-area
                drivable area, absurd extent, raster beyond ``MAX_MAP_RASTER_BYTES``) or fails
                to build.
        """
        s = self.settings
        return build_map_state(
            vector_map, s.dac_enabled, s.raster_resolution_m, superseded, s.dac_margin_m
        )

    def prepare_map(
        self,
        data: bytes | str,
        source: str = "<map message>",
        superseded: Callable[[], bool] | None = None,
    ) -> MapState:
        """Parse an AV2 map JSON document and build its state (does not install it).

        Args:
            data: the JSON text.
            source: origin for error messages (the topic name).
            superseded: asked between build stages (``serve.map_builder``).

        Returns:
            The state, ready for :meth:`install_map`.

        Raises:
            MapRejectedError: malformed JSON (cause ``malformed_json``), an unusable map
                (``invalid_map``) or one too large to rasterize (``map_too_large``); nothing
                else.
        """
        return self.build_map_state(parse_map_json(data, source), superseded)

    def install_map(self, state: MapState) -> None:
        """Make a fully built map the one in force (one reference assignment)."""
        self._map = state

    def load_map_json(self, data: bytes | str, source: str = "<map message>") -> MapState:
        """Parse, build and install a map on the calling thread (:meth:`prepare_map`).

        The previous map stays in force when this raises. The node builds off its answering
        thread with ``serve.map_builder.MapBuilder`` instead.

        Returns:
            The new map state.

        Raises:
            MapRejectedError: as :meth:`prepare_map`; nothing else.
        """
        state = self.prepare_map(data, source)
        self.install_map(state)
        return state

    def _rejected(
        self, query: TrackQuery, reason: str, t0: float, map_id: str | None
    ) -> AnchorResult:
        anchors, ids = empty_anchors()
        return AnchorResult(
            track_id=shown_track_id(query.track_id),
            stamp_ns=query.stamp_ns,
            valid=False,
            reason=reason,
            scene_type=SCENE_UNKNOWN,
            set_name=None,
            k_total=0,
            anchor_ids=ids,
            local_set=anchors,
            pose=(query.x, query.y, query.yaw),
            placed=False,
            frame_id=self.settings.map_frame,
            dac=None,
            scene=None,
            map_id=map_id,
            seconds=time.perf_counter() - t0,
        )

    def check(self, query: TrackQuery, state: MapState | None) -> str | None:
        """The reject cause of a track state against a map, or None when it is usable."""
        problem = track_id_problem(query.track_id)
        if problem is not None:
            return problem
        if query.frame_id != self.settings.map_frame:
            return REJECT_WRONG_FRAME
        if not all(math.isfinite(v) for v in (query.x, query.y, query.yaw)):
            return REJECT_NAN_POSE
        if query.stamp_ns < 0:
            return REJECT_BAD_STAMP
        if state is None:
            return REJECT_NO_MAP
        if not state.contains_pose(query.x, query.y, self.settings.classifier.search_radius_m):
            return REJECT_OFF_MAP
        return None

    def answer(self, query: TrackQuery, cloud: bool = False, xy: bool = True) -> AnchorResult:
        """Anchors for one track state (never raises on bad input; see the module docstring).

        Args:
            query: the track state.
            cloud: also write the kept anchors' cloud points (``AnchorResult.cloud``).
            xy: write the kept anchors (``AnchorResult.xy``); False: the kept ids only (the
                same pruning rule, ``dac.prune.prune``), for the compact selection output.

        Returns:
            The result; ``valid`` False with a ``reason`` and no anchors for a rejected input.
        """
        t0 = time.perf_counter()
        state = self._map  # one read: the whole answer uses this map
        map_id = state.map_id if state is not None else None
        reason = self.check(query, state)
        if reason is not None or state is None:
            return self._rejected(query, reason or REJECT_NO_MAP, t0, map_id)
        position = np.array([query.x, query.y], dtype=np.float64)
        speed = query.speed if math.isfinite(query.speed) else None
        scene = classify_scene(
            state.lane_graph, position, query.yaw, self.settings.classifier, speed=speed
        )
        maneuver = (  # the turns the goal lanes allow, for a scheme split by them (issue 23)
            goal_lane_key(state.lane_graph, scene, query.yaw, self.scheme.turn_deg)
            if self.scheme.by_maneuver
            else KEY_ANY
        )
        cluster = self.scheme.cluster_of(scene.scene_type, query.speed, maneuver)
        key = self.scheme.serve_key(scene.scene_type, query.speed, maneuver)
        served = self.sets[key]
        local = served.trajectories
        k_total = int(local.shape[0])
        to_map = self.settings.output_frame == OUTPUT_FRAME_MAP
        frame_id = self.settings.map_frame if to_map else actor_frame_id(query.track_id)
        dac: float | None = None
        fallback = False
        mode = DAC_MODE_OFF
        pose = (query.x, query.y, query.yaw)
        pool, parts = self.pool, self.settings.kernel_threads
        if state.area is None:
            kept = (
                place_kept(
                    local, np.arange(k_total), pose, to_map, cloud=cloud, pool=pool, parts=parts
                )
                if xy or cloud
                else KeptAnchors(np.arange(k_total, dtype=np.uint32), array.array("f"), None)
            )
        else:  # one kernel pass: place, test (exact) and write the kept anchors' buffers
            args = (state.area, local, query.x, query.y, query.yaw, self.arcs[key])
            rule, reach = self.settings.prune_rule, self.reach[key]
            if not (xy or cloud):  # the ids only: the pruning rule, no buffers written
                pruned = prune(*args, rule, reach, pool=pool, parts=parts)
                kept = KeptAnchors(pruned.ids, array.array("f"), None)
            else:
                pruned, kept = prune_place(
                    *args, rule, reach, place=to_map, cloud=cloud, pool=pool, parts=parts
                )
            if pruned.ids.size == 0:  # min_kept 0 (strict): never valid with zero anchors
                return self._rejected(query, REJECT_NO_COMPLIANT_ANCHOR, t0, map_id)
            fallback = pruned.fallback
            dac = float(pruned.compliant) / float(k_total)
            mode = pruned.dac_mode
        return AnchorResult(
            track_id=query.track_id,
            stamp_ns=query.stamp_ns,
            valid=True,
            reason=None,
            scene_type=scene.scene_type,
            set_name=served.name,
            k_total=k_total,
            anchor_ids=kept.ids,
            local_set=local,
            pose=pose,
            placed=to_map,
            frame_id=frame_id,
            dac=dac,
            scene=scene,
            map_id=map_id,
            seconds=time.perf_counter() - t0,
            cluster=cluster,
            maneuver=maneuver,
            dac_fallback=fallback,
            dac_mode=mode,
            xy=kept.xy,
            cloud=kept.cloud,
        )
