"""The node's core, without ROS: classify one track, pick its set, place it, prune it for DAC.

:class:`AnchorService` holds the anchor sets served per scene type (loaded once from a
manifest) and the current map (:class:`MapState`: the parsed vector map, its lane graph, its
drivable-area raster and its extent, built completely before one reference is swapped, so an
answer never sees a half-built map). :meth:`AnchorService.answer` handles one focal-track state:

1. check the input (track id, frame, finite pose, a map, the pose within the map's extent);
2. classify the scene on the cached lane graph (Algorithm 1, SPEC section 3);
3. pick the set served for the scene type (the fallback set sampled from T_full for
   ``unknown``);
4. place the set at the track's pose (``xy = local @ R(yaw).T + p``, SPEC section 2);
5. keep the anchors whose 60 points all lie in the drivable area (the paper's DAC,
   ``DAC = (|T'| - n) / |T'|`` with n the off-road anchors), on the raster built once per map,
   its boundary cells decided exactly by the polygons (``trajset_ros.dac.exact``).

The node (``trajset_ros/ros/node.py``) and the latency benchmark use it; it never raises on a bad
track state: a rejected input comes back as an :class:`AnchorResult` with ``valid`` False, a
``reason`` and no anchors.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt
import orjson

from trajset_ros.av2.vector_map import MapFormatError, VectorMap
from trajset_ros.classify.lane_graph import LaneGraph, get_lane_graph
from trajset_ros.classify.scene_type import SceneResult, classify_scene
from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.core.array_types import NDArrayFloat32, NDArrayFloat64
from trajset_ros.core.constants import NUM_FUTURE_STEPS, SCENE_TYPES, SCENE_UNKNOWN
from trajset_ros.core.errors import TrajsetError
from trajset_ros.core.parallel import kernel_pool
from trajset_ros.dac.exact import (
    ExactDrivableArea,
    arc_lengths,
    dac_mask_exact_at_pose,
)
from trajset_ros.dac.placement import place_set
from trajset_ros.dac.raster import DrivableAreaRaster
from trajset_ros.sets.artifacts import TrajectorySet, load_manifest

NDArrayUInt32 = npt.NDArray[np.uint32]

OUTPUT_FRAME_MAP: Final[str] = "map"
OUTPUT_FRAME_ACTOR: Final[str] = "actor"
OUTPUT_FRAMES: Final[tuple[str, str]] = (OUTPUT_FRAME_MAP, OUTPUT_FRAME_ACTOR)
DEFAULT_MAP_FRAME: Final[str] = "map"
MAX_RASTER_RESOLUTION_M: Final[float] = 5.0

# Why a track state is not answered with anchors (counted per cause in diagnostics).
REJECT_NO_MAP: Final[str] = "no_map"
REJECT_NO_TRACK_ID: Final[str] = "no_track_id"
REJECT_WRONG_FRAME: Final[str] = "wrong_frame"
REJECT_NAN_POSE: Final[str] = "nan_pose"
REJECT_OFF_MAP: Final[str] = "off_map"
REJECT_CAUSES: Final[tuple[str, ...]] = (
    REJECT_NO_MAP,
    REJECT_NO_TRACK_ID,
    REJECT_WRONG_FRAME,
    REJECT_NAN_POSE,
    REJECT_OFF_MAP,
)
# Why a map message is refused (the previous map, if any, stays in force).
MAP_REJECT_MALFORMED_JSON: Final[str] = "malformed_json"
MAP_REJECT_INVALID: Final[str] = "invalid_map"
MAP_REJECT_CAUSES: Final[tuple[str, str]] = (MAP_REJECT_MALFORMED_JSON, MAP_REJECT_INVALID)

MAX_KERNEL_THREADS: Final[int] = 16


class ServiceSettingsError(TrajsetError):
    """Service settings out of range; the message starts with the field's name."""


class MapRejectedError(MapFormatError):
    """A map message that cannot be used; ``cause`` is one of :data:`MAP_REJECT_CAUSES`."""

    def __init__(self, message: str, cause: str) -> None:
        super().__init__(message)
        self.cause = cause


@dataclass(frozen=True)
class ServiceSettings:
    """How the service answers a track.

    Attributes:
        classifier: Algorithm 1 settings (SPEC section 3).
        dac_enabled: prune anchors that leave the drivable area.
        raster_resolution_m: cell size of the drivable-area raster.
        output_frame: ``map`` (anchors placed at the pose) or ``actor`` (anchors as stored;
            the DAC check still uses the placed set).
        map_frame: the frame id the focal-track messages must carry.
        kernel_threads: threads the DAC pass of an answer is split over (1: the calling
            thread alone; the node also splits its message filling over :attr:`pool`).
    """

    classifier: ClassifierSettings = field(default_factory=ClassifierSettings)
    dac_enabled: bool = True
    raster_resolution_m: float = 0.1
    output_frame: str = OUTPUT_FRAME_MAP
    map_frame: str = DEFAULT_MAP_FRAME
    kernel_threads: int = 1

    def __post_init__(self) -> None:
        """Validate the fields (the one place these rules are checked; the node's too).

        Raises:
            ServiceSettingsError: a field out of range, naming it.
        """
        if self.output_frame not in OUTPUT_FRAMES:
            raise ServiceSettingsError(
                f"output_frame: expected one of {OUTPUT_FRAMES}, got {self.output_frame!r}"
            )
        res = self.raster_resolution_m
        if not (math.isfinite(res) and 0.0 < res <= MAX_RASTER_RESOLUTION_M):
            raise ServiceSettingsError(
                f"raster_resolution_m: expected a value in (0, {MAX_RASTER_RESOLUTION_M:g}] m, "
                f"got {res}"
            )
        if not self.map_frame.strip():
            raise ServiceSettingsError("map_frame: must not be empty")
        if not 1 <= self.kernel_threads <= MAX_KERNEL_THREADS:
            raise ServiceSettingsError(
                f"kernel_threads: expected 1..{MAX_KERNEL_THREADS}, got {self.kernel_threads}"
            )


@dataclass(frozen=True)
class TrackQuery:
    """One focal-track state (what a ``nav_msgs/Odometry`` message carries).

    Attributes:
        track_id: the track's id (``child_frame_id``).
        frame_id: the frame of the pose (``header.frame_id``).
        stamp_ns: the input's stamp in nanoseconds.
        x: position x in the map frame.
        y: position y in the map frame.
        yaw: heading in radians (NaN for an unusable orientation).
        speed: speed in m/s (used only by a speed-dependent goal bound of the classifier).
    """

    track_id: str
    frame_id: str
    stamp_ns: int
    x: float
    y: float
    yaw: float
    speed: float = math.nan


@dataclass(frozen=True)
class MapState:
    """Everything built from one map; replaced as a whole.

    Attributes:
        vector_map: the parsed map.
        lane_graph: its lane graph (Algorithm 1's G).
        area: its drivable area: the raster, boundary cells decided exactly (None: DAC off).
        bounds: (4,) xmin, ymin, xmax, ymax of its lanes and drivable areas.
        build_seconds: time taken to build graph and raster.
    """

    vector_map: VectorMap
    lane_graph: LaneGraph
    area: ExactDrivableArea | None
    bounds: NDArrayFloat64
    build_seconds: float

    @property
    def raster(self) -> DrivableAreaRaster | None:
        """The drivable-area raster (None when DAC is off)."""
        return self.area.raster if self.area is not None else None

    @property
    def map_id(self) -> str:
        """The map's id."""
        return self.vector_map.map_id

    def contains_pose(self, x: float, y: float, margin_m: float) -> bool:
        """Whether (x, y) lies within the map's extent grown by ``margin_m``."""
        b = self.bounds
        return bool(
            b[0] - margin_m <= x <= b[2] + margin_m and b[1] - margin_m <= y <= b[3] + margin_m
        )


@dataclass(frozen=True)
class AnchorResult:
    """The answer for one track state.

    Attributes:
        track_id: the track's id.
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
        frame_id: the output frame: the map frame, or the track id for ``actor``.
        dac: share of the placed set inside the drivable area, M / K (None: DAC off or
            rejected).
        scene: the classifier's result (None when rejected before classification).
        map_id: the map the answer used.
        seconds: processing time of :meth:`AnchorService.answer`.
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

    @property
    def k_kept(self) -> int:
        """Number of kept anchors M."""
        return int(self.anchor_ids.shape[0])

    @cached_property
    def anchors(self) -> NDArrayFloat32:
        """(M, 60, 2) float32 kept anchors in the output frame (computed on first use).

        The node does not use this: ``ros.anchor_msgs.anchor_messages`` places the kept anchors
        straight into the message buffers, with the same arithmetic as :func:`place_set`.
        """
        if self.k_kept == 0:
            return _empty_anchors()[0]
        kept = self.local_set[self.anchor_ids]
        if not self.placed:
            return np.ascontiguousarray(kept)
        return place_set(kept, *self.pose)


def _empty_anchors() -> tuple[NDArrayFloat32, NDArrayUInt32]:
    return (
        np.zeros((0, NUM_FUTURE_STEPS, 2), dtype=np.float32),
        np.zeros(0, dtype=np.uint32),
    )


def map_bounds(vector_map: VectorMap) -> NDArrayFloat64:
    """(4,) xmin, ymin, xmax, ymax over a map's lane boundaries and drivable areas."""
    parts: list[NDArrayFloat64] = list(vector_map.drivable_areas)
    for lane in vector_map.lanes.values():
        parts.extend((lane.left_boundary[:, :2], lane.right_boundary[:, :2], lane.centerline))
    pts = np.vstack(parts)
    return np.array([*pts.min(axis=0), *pts.max(axis=0)], dtype=np.float64)


class AnchorService:
    """Loaded sets + current map -> anchors for one track (see the module docstring).

    Args:
        sets: scene type -> the set served for it (``intersection``, ``non_intersection``,
            ``unknown``); as returned by ``Manifest.load_served``.
        settings: how to answer.

    Raises:
        ValueError: a scene type without a set.
    """

    def __init__(self, sets: Mapping[str, TrajectorySet], settings: ServiceSettings) -> None:
        missing = [t for t in SCENE_TYPES if t not in sets]
        if missing:
            raise ValueError(f"sets: no set for scene types {missing}")
        self.sets: dict[str, TrajectorySet] = {t: sets[t] for t in SCENE_TYPES}
        # Cumulative length along each anchor, for the DAC kernel's clearance skips.
        self.arcs: dict[str, NDArrayFloat32] = {
            t: arc_lengths(s.trajectories) for t, s in self.sets.items()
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
        return cls(load_manifest(path).load_served(), settings)

    def warm_up(self) -> None:
        """Load the compiled kernels (numba cache) on a tiny map, so the first answer is fast."""
        square = np.array([[-50.0, -50.0], [50.0, -50.0], [50.0, 50.0], [-50.0, 50.0]])
        area = ExactDrivableArea.from_polygons(
            [square], DrivableAreaRaster.from_polygons([square], 1.0)
        )
        local = self.sets[SCENE_UNKNOWN].trajectories[:2]
        dac_mask_exact_at_pose(area, local, 0.0, 0.0, 0.0, self.arcs[SCENE_UNKNOWN][:2])
        place_set(local, 0.0, 0.0, 0.0)

    @property
    def map_state(self) -> MapState | None:
        """The map in force (None before the first good map)."""
        return self._map

    def build_map_state(self, vector_map: VectorMap) -> MapState:
        """Build the lane graph, raster and extent of a map (does not install it).

        Raises:
            MapRejectedError: a map without drivable area.
        """
        t0 = time.perf_counter()
        if not vector_map.drivable_areas:
            raise MapRejectedError(
                f"{vector_map.source}: the map has no drivable area", MAP_REJECT_INVALID
            )
        graph = get_lane_graph(vector_map)
        area = (
            ExactDrivableArea.from_map(vector_map, self.settings.raster_resolution_m)
            if self.settings.dac_enabled
            else None
        )
        return MapState(
            vector_map=vector_map,
            lane_graph=graph,
            area=area,
            bounds=map_bounds(vector_map),
            build_seconds=time.perf_counter() - t0,
        )

    def install_map(self, state: MapState) -> None:
        """Make a fully built map the one in force (one reference assignment)."""
        self._map = state

    def load_map_json(self, data: bytes | str, source: str = "<map message>") -> MapState:
        """Parse an AV2 map JSON document, build its state and install it.

        The previous map stays in force when this raises.

        Args:
            data: the JSON text.
            source: origin for error messages (the topic name).

        Returns:
            The new map state.

        Raises:
            MapRejectedError: malformed JSON (cause ``malformed_json``) or an unusable map
                (cause ``invalid_map``).
        """
        try:
            vector_map = VectorMap.from_json(data, source=source)
        except MapFormatError as exc:
            cause = (
                MAP_REJECT_MALFORMED_JSON
                if isinstance(exc.__cause__, orjson.JSONDecodeError)
                else MAP_REJECT_INVALID
            )
            raise MapRejectedError(str(exc), cause) from exc
        state = self.build_map_state(vector_map)
        self.install_map(state)
        return state

    def _rejected(
        self, query: TrackQuery, reason: str, t0: float, map_id: str | None
    ) -> AnchorResult:
        anchors, ids = _empty_anchors()
        return AnchorResult(
            track_id=query.track_id,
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
        if not query.track_id:
            return REJECT_NO_TRACK_ID
        if query.frame_id != self.settings.map_frame:
            return REJECT_WRONG_FRAME
        if not all(math.isfinite(v) for v in (query.x, query.y, query.yaw)):
            return REJECT_NAN_POSE
        if state is None:
            return REJECT_NO_MAP
        if not state.contains_pose(query.x, query.y, self.settings.classifier.search_radius_m):
            return REJECT_OFF_MAP
        return None

    def answer(self, query: TrackQuery) -> AnchorResult:
        """Anchors for one track state (never raises on bad input; see the module docstring).

        Args:
            query: the track state.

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
        served = self.sets[scene.scene_type]
        local = served.trajectories
        k_total = int(local.shape[0])
        to_map = self.settings.output_frame == OUTPUT_FRAME_MAP
        frame_id = self.settings.map_frame if to_map else query.track_id
        dac: float | None = None
        if state.area is None:
            ids = np.arange(k_total, dtype=np.uint32)
        else:  # one fused kernel: place and test (exact) without materializing the set
            mask = dac_mask_exact_at_pose(
                state.area,
                local,
                query.x,
                query.y,
                query.yaw,
                self.arcs[scene.scene_type],
                pool=self.pool,
                parts=self.settings.kernel_threads,
            )
            ids = np.flatnonzero(mask).astype(np.uint32)
            dac = float(ids.size) / float(k_total)
        return AnchorResult(
            track_id=query.track_id,
            stamp_ns=query.stamp_ns,
            valid=True,
            reason=None,
            scene_type=scene.scene_type,
            set_name=served.name,
            k_total=k_total,
            anchor_ids=ids,
            local_set=local,
            pose=(query.x, query.y, query.yaw),
            placed=to_map,
            frame_id=frame_id,
            dac=dac,
            scene=scene,
            map_id=map_id,
            seconds=time.perf_counter() - t0,
        )
