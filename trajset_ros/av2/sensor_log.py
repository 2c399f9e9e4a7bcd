"""AV2 sensor-dataset log -> AV2 motion-forecasting scenarios (``trajset av2 from-sensor-log``).

A sensor log holds 3-D cuboid tracks in the ego-vehicle frame at each 10 Hz sweep
(``annotations.feather``), the ego poses in the city frame (``city_SE3_egovehicle.feather``) and
the city vector map without centerlines (``map/log_map_archive_*.json``). Every run of 110
consecutive frames of a vehicle track gives one forecasting scenario (a *window*, SPEC section 2):
that track is the focal track (category ``FOCAL_TRACK``, type ``vehicle``), every other track
seen in the window is an other agent with its forecasting object type, and the ego vehicle is
the ``AV`` track. Positions, headings and velocities are in the city frame; velocities are
central differences of the positions over the track's contiguous sweeps (one-sided at the ends),
in m/s (the ego's too, from its pose at each sweep). Scenarios are written in the dataset's
own layout, one folder per scenario with ``scenario_<id>.parquet`` and
``log_map_archive_<id>.json``, the table in av2's schema (from numpy, or through av2's own
``serialize_argoverse_scenario_parquet``: tests check both load identically with av2's loader)
and the map as a forecasting map (centerlines derived from the lane boundaries as av2 does,
drivable areas kept). A track of another agent is ``SCORED_TRACK`` when it has all 110 steps
and a dynamic type, ``UNSCORED_TRACK`` with all steps otherwise, else ``TRACK_FRAGMENT``; the
AV is ``UNSCORED_TRACK`` as in the forecasting dataset.
Scenario ids are deterministic: ``uuid5(SCENARIO_ID_NAMESPACE, "<log id>/<track uuid>/<start>")``.
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np
import orjson

from trajset_ros.av2.scenarios import MAP_PREFIX, SCENARIO_PREFIX, ScenarioFiles
from trajset_ros.av2.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayFloat64, NDArrayInt
from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.core.constants import NUM_OBSERVED_STEPS, NUM_TOTAL_STEPS
from trajset_ros.core.errors import TrajsetError

if TYPE_CHECKING:
    from av2.datasets.motion_forecasting.data_schema import ArgoverseScenario

ANNOTATIONS_FILE: Final[str] = "annotations.feather"
EGO_POSES_FILE: Final[str] = "city_SE3_egovehicle.feather"
AV_TRACK_ID: Final[str] = "AV"
SCENARIO_ID_NAMESPACE: Final[uuid.UUID] = uuid.UUID("6f1c3b0e-2a57-5d8e-9b43-7a2e5c1d0f64")
MOVING_BICYCLE_M: Final[float] = 2.0  # a BICYCLE track that spans this is ridden (cyclist)
_ANNOTATION_COLUMNS: Final[tuple[str, ...]] = (
    "timestamp_ns",
    "track_uuid",
    "category",
    "qw",
    "qx",
    "qy",
    "qz",
    "tx_m",
    "ty_m",
    "tz_m",
)
_POSE_COLUMNS: Final[tuple[str, ...]] = ("timestamp_ns", "qw", "qx", "qy", "qz", "tx_m", "ty_m")

# AV2 sensor categories -> AV2 motion-forecasting ObjectType values. BICYCLE is ``cyclist``
# when the track moves at least MOVING_BICYCLE_M, else ``riderless_bicycle``; categories not
# listed are ``unknown``.
CATEGORY_TO_OBJECT_TYPE: Final[dict[str, str]] = {
    "REGULAR_VEHICLE": "vehicle",
    "LARGE_VEHICLE": "vehicle",
    "BOX_TRUCK": "vehicle",
    "TRUCK": "vehicle",
    "TRUCK_CAB": "vehicle",
    "VEHICULAR_TRAILER": "vehicle",
    "BUS": "bus",
    "SCHOOL_BUS": "bus",
    "ARTICULATED_BUS": "bus",
    "PEDESTRIAN": "pedestrian",
    "OFFICIAL_SIGNALER": "pedestrian",
    "WHEELCHAIR": "pedestrian",
    "BICYCLIST": "cyclist",
    "WHEELED_RIDER": "cyclist",
    "MOTORCYCLE": "motorcyclist",
    "MOTORCYCLIST": "motorcyclist",
    "BOLLARD": "static",
    "SIGN": "static",
    "STOP_SIGN": "static",
    "CONSTRUCTION_CONE": "construction",
    "CONSTRUCTION_BARREL": "construction",
    "MESSAGE_BOARD_TRAILER": "construction",
    "MOBILE_PEDESTRIAN_CROSSING_SIGN": "construction",
    "TRAFFIC_LIGHT_TRAILER": "construction",
}
FOCAL_OBJECT_TYPE: Final[str] = "vehicle"
DYNAMIC_OBJECT_TYPES: Final[frozenset[str]] = frozenset(
    {"vehicle", "bus", "pedestrian", "cyclist", "motorcyclist"}
)
# Map-file city codes -> the city names of the forecasting dataset.
CITY_NAMES: Final[dict[str, str]] = {
    "ATX": "austin",
    "DTW": "dearborn",
    "MIA": "miami",
    "PAO": "palo-alto",
    "PIT": "pittsburgh",
    "WDC": "washington-dc",
}
_MAP_NAME: Final[re.Pattern[str]] = re.compile(r"____([A-Z]{3})_city_(\d+)$")


class SensorLogError(TrajsetError):
    """A sensor log that cannot be converted; the message names the file and the field."""


@dataclass(frozen=True, eq=False)
class SensorTrack:
    """One annotated track (or the ego vehicle) of a sensor log, in the city frame.

    Attributes:
        track_id: the track uuid (``AV`` for the ego vehicle).
        category: the sensor-dataset category (``EGO_VEHICLE`` for the ego vehicle).
        object_type: the forecasting object type.
        frames: (n,) int64 frame indices (into :attr:`SensorLog.timestamps_ns`), ascending.
        positions: (n, 2) float64 cuboid centres (x, y), metres.
        headings: (n,) float64 yaw in the city frame, radians.
        velocities: (n, 2) float64 velocities, m/s.
    """

    track_id: str
    category: str
    object_type: str
    frames: NDArrayInt
    positions: NDArrayFloat64
    headings: NDArrayFloat64
    velocities: NDArrayFloat64

    def runs(self) -> list[tuple[int, int]]:
        """Runs of consecutive frames as (first frame, length), in order."""
        if len(self.frames) == 0:
            return []
        breaks = np.flatnonzero(np.diff(self.frames) != 1)
        starts = np.r_[0, breaks + 1]
        ends = np.r_[breaks, len(self.frames) - 1]
        return [(int(self.frames[s]), int(e - s + 1)) for s, e in zip(starts, ends, strict=True)]


@dataclass(frozen=True, eq=False)
class SensorLog:
    """A sensor log read into city-frame tracks.

    Attributes:
        log_id: the log's id (its folder name).
        log_dir: the log folder.
        city_name: forecasting city name (``pittsburgh``, ...).
        map_path: the log's ``log_map_archive_*.json``.
        map_id: the city map id in the map file name, if any.
        timestamps_ns: (F,) int64 annotation sweep timestamps, ascending (frame index = position).
        tracks: annotated tracks by id.
        ego: the ego vehicle (``AV``) at every frame.
    """

    log_id: str
    log_dir: Path
    city_name: str
    map_path: Path
    map_id: int | None
    timestamps_ns: NDArrayInt
    tracks: dict[str, SensorTrack]
    ego: SensorTrack


@dataclass(frozen=True)
class Window:
    """110 consecutive frames of one vehicle track: one forecasting scenario.

    Attributes:
        track_id: the focal track's uuid.
        start_frame: the frame of timestep 0.
    """

    track_id: str
    start_frame: int

    def scenario_id(self, log_id: str) -> str:
        """The deterministic scenario id of this window in log ``log_id``."""
        return str(
            uuid.uuid5(SCENARIO_ID_NAMESPACE, f"{log_id}/{self.track_id}/{self.start_frame}")
        )


def _read_feather(path: Path, columns: Sequence[str]) -> dict[str, Any]:
    import pyarrow as pa
    import pyarrow.feather as pf

    if not path.is_file():
        raise SensorLogError(f"{path}: file not found")
    try:
        table = pf.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise SensorLogError(f"{path}: unreadable feather file: {exc}") from exc
    missing = [c for c in columns if c not in table.column_names]
    if missing:
        raise SensorLogError(f"{path}: missing column '{missing[0]}'")
    return {c: table.column(c).to_numpy(zero_copy_only=False) for c in columns}


def _rotations(cols: dict[str, Any]) -> NDArrayFloat64:
    from av2.geometry.geometry import quat_to_mat

    quat = np.stack([cols["qw"], cols["qx"], cols["qy"], cols["qz"]], axis=1).astype(np.float64)
    return np.asarray(quat_to_mat(quat), dtype=np.float64)


def _velocities(positions: NDArrayFloat64, times_s: NDArrayFloat64) -> NDArrayFloat64:
    """(n, 2) velocities: central differences over contiguous frames, zero for a single frame."""
    if len(positions) < 2:
        return np.zeros_like(positions)
    return np.asarray(np.gradient(positions, times_s, axis=0), dtype=np.float64)


def _yaw(rot: NDArrayFloat64) -> NDArrayFloat64:
    """Yaw of (n, 3, 3) rotations (rotation of the body x axis about z)."""
    return np.arctan2(rot[:, 1, 0], rot[:, 0, 0])


def find_log_map(log_dir: Path) -> Path:
    """The ``map/log_map_archive_*.json`` of a sensor log.

    Raises:
        SensorLogError: none or several.
    """
    maps = sorted((log_dir / "map").glob(f"{MAP_PREFIX}*.json"))
    if len(maps) != 1:
        raise SensorLogError(
            f"{log_dir / 'map'}: expected one {MAP_PREFIX}*.json, found {len(maps)}"
        )
    return maps[0]


def load_sensor_log(log_dir: Path | str) -> SensorLog:
    """Read a sensor log's annotations and ego poses into city-frame tracks.

    Args:
        log_dir: folder with ``annotations.feather``, ``city_SE3_egovehicle.feather``, ``map/``.

    Returns:
        The log; every annotation sweep is a frame.

    Raises:
        SensorLogError: missing or bad files, a missing column, an annotation sweep without an
            ego pose, or non-finite values.
    """
    d = Path(log_dir)
    map_path = find_log_map(d)
    m = _MAP_NAME.search(map_path.stem)
    city_name = CITY_NAMES.get(m.group(1), m.group(1).lower()) if m else "unknown"
    map_id = int(m.group(2)) if m else None

    ann_path, pose_path = d / ANNOTATIONS_FILE, d / EGO_POSES_FILE
    ann = _read_feather(ann_path, _ANNOTATION_COLUMNS)
    poses = _read_feather(pose_path, _POSE_COLUMNS)
    for path, cols in ((ann_path, ann), (pose_path, poses)):
        for c in cols:
            if (
                c not in ("track_uuid", "category")
                and not np.isfinite(np.asarray(cols[c], dtype=np.float64)).all()
            ):
                raise SensorLogError(f"{path}: column '{c}' has NaN or infinite values")
    if len(ann["timestamp_ns"]) == 0:
        raise SensorLogError(f"{ann_path}: no annotations")

    ann_ts = np.asarray(ann["timestamp_ns"], dtype=np.int64)
    sweeps = np.unique(ann_ts)
    pose_ts = np.asarray(poses["timestamp_ns"], dtype=np.int64)
    order = np.argsort(pose_ts, kind="stable")
    pose_ts = pose_ts[order]
    poses = {k: np.asarray(v)[order] for k, v in poses.items()}
    idx = np.searchsorted(pose_ts, sweeps)
    ok = (idx < len(pose_ts)) & (pose_ts[np.minimum(idx, len(pose_ts) - 1)] == sweeps)
    if not ok.all():
        bad = int(sweeps[np.flatnonzero(~ok)[0]])
        raise SensorLogError(f"{pose_path}: no ego pose at annotation timestamp_ns {bad}")

    # Relative times: absolute nanoseconds do not fit a float64 exactly.
    times_s = (sweeps - sweeps[0]).astype(np.float64) * 1e-9
    # Ego: its pose at every sweep, velocities over the sweeps like every other track.
    ego_rot_all = _rotations(poses)
    ego_xy_all = np.stack([poses["tx_m"], poses["ty_m"]], axis=1).astype(np.float64)
    ego = SensorTrack(
        track_id=AV_TRACK_ID,
        category="EGO_VEHICLE",
        object_type=FOCAL_OBJECT_TYPE,
        frames=np.arange(len(sweeps), dtype=np.int64),
        positions=ego_xy_all[idx],
        headings=_yaw(ego_rot_all[idx]),
        velocities=_velocities(ego_xy_all[idx], times_s),
    )

    # Cuboids: city_T_obj = city_T_ego @ ego_T_obj.
    frame = np.searchsorted(sweeps, ann_ts)
    pose_row = idx[frame]
    ego_rot = ego_rot_all[pose_row]
    t_ego = np.stack([ann["tx_m"], ann["ty_m"], ann["tz_m"]], axis=1).astype(np.float64)
    city_xy = np.einsum("nij,nj->ni", ego_rot, t_ego)[:, :2] + ego_xy_all[pose_row]
    city_yaw = _yaw(ego_rot @ _rotations(ann))

    track_ids = np.asarray(ann["track_uuid"], dtype=object)
    categories = np.asarray(ann["category"], dtype=object)
    order = np.lexsort((frame, track_ids))
    tracks: dict[str, SensorTrack] = {}
    uniq, first = np.unique(track_ids[order], return_index=True)
    bounds = [*first.tolist(), len(order)]
    for k, tid in enumerate(uniq):
        rows = order[bounds[k] : bounds[k + 1]]
        fr = frame[rows].astype(np.int64)
        if len(np.unique(fr)) != len(fr):
            raise SensorLogError(f"{ann_path}: track_uuid {tid} has two cuboids in one sweep")
        xy = city_xy[rows]
        vel = np.zeros_like(xy)
        breaks = np.flatnonzero(np.diff(fr) != 1) + 1
        for seg in np.split(np.arange(len(fr)), breaks):
            vel[seg] = _velocities(xy[seg], times_s[fr[seg]])
        category = str(categories[rows[0]])
        tracks[str(tid)] = SensorTrack(
            track_id=str(tid),
            category=category,
            object_type=object_type_of(category, xy),
            frames=fr,
            positions=xy,
            headings=city_yaw[rows],
            velocities=vel,
        )
    return SensorLog(
        log_id=d.name,
        log_dir=d,
        city_name=city_name,
        map_path=map_path,
        map_id=map_id,
        timestamps_ns=sweeps,
        tracks=tracks,
        ego=ego,
    )


def object_type_of(category: str, positions: NDArrayFloat64) -> str:
    """Forecasting ObjectType value of a sensor category (:data:`CATEGORY_TO_OBJECT_TYPE`).

    Args:
        category: the sensor-dataset category.
        positions: (n, 2) the track's positions (a BICYCLE that moves is a cyclist).

    Returns:
        An av2 ``ObjectType`` value.
    """
    if category == "BICYCLE":
        extent = float(np.linalg.norm(positions - positions[0], axis=1).max())
        return "cyclist" if extent >= MOVING_BICYCLE_M else "riderless_bicycle"
    return CATEGORY_TO_OBJECT_TYPE.get(category, "unknown")


def enumerate_windows(log: SensorLog, stride: int = 1) -> list[Window]:
    """Every 110-frame window of every vehicle track, at ``stride`` frames.

    Windows start at ``run_start + k * stride`` inside each run of consecutive frames.

    Args:
        log: the sensor log.
        stride: frames between window starts of one track (>= 1).

    Returns:
        Windows sorted by track id, then start frame.

    Raises:
        ValueError: stride < 1.
    """
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    out: list[Window] = []
    for tid in sorted(log.tracks):
        track = log.tracks[tid]
        if track.object_type != FOCAL_OBJECT_TYPE:
            continue
        for start, length in track.runs():
            for f0 in range(start, start + length - NUM_TOTAL_STEPS + 1, stride):
                out.append(Window(tid, f0))
    return out


def _track_category(n_steps: int, object_type: str) -> int:
    """av2 TrackCategory value of an other agent in a window.

    ``SCORED_TRACK`` (2): all 110 steps and a dynamic type; ``UNSCORED_TRACK`` (1): all 110
    steps; ``TRACK_FRAGMENT`` (0): fewer.
    """
    if n_steps < NUM_TOTAL_STEPS:
        return 0
    return 2 if object_type in DYNAMIC_OBJECT_TYPES else 1


def window_scenario(log: SensorLog, window: Window) -> ArgoverseScenario:
    """The AV2 forecasting scenario of one window (av2 objects, ready to serialize).

    Args:
        log: the sensor log.
        window: one of :func:`enumerate_windows`.

    Returns:
        The scenario: focal track first, then other agents (by id), then the ``AV`` track.

    Raises:
        ValueError: the focal track does not cover the window.
    """
    from av2.datasets.motion_forecasting.data_schema import (
        ArgoverseScenario,
        ObjectState,
        ObjectType,
        Track,
        TrackCategory,
    )

    f0, f1 = window.start_frame, window.start_frame + NUM_TOTAL_STEPS
    focal = log.tracks[window.track_id]
    if np.count_nonzero((focal.frames >= f0) & (focal.frames < f1)) != NUM_TOTAL_STEPS:
        raise ValueError(
            f"{log.log_id}: track {window.track_id} does not cover frames {f0}..{f1 - 1}"
        )

    def to_track(t: SensorTrack, category: int | None) -> Track | None:
        sel = np.flatnonzero((t.frames >= f0) & (t.frames < f1))
        if len(sel) == 0:
            return None
        steps = (t.frames[sel] - f0).tolist()
        xs, ys = t.positions[sel, 0].tolist(), t.positions[sel, 1].tolist()
        hs = t.headings[sel].tolist()
        vxs, vys = t.velocities[sel, 0].tolist(), t.velocities[sel, 1].tolist()
        states = [
            ObjectState(
                observed=steps[i] < NUM_OBSERVED_STEPS,
                timestep=steps[i],
                position=(xs[i], ys[i]),
                heading=hs[i],
                velocity=(vxs[i], vys[i]),
            )
            for i in range(len(sel))
        ]
        cat = _track_category(len(sel), t.object_type) if category is None else category
        return Track(t.track_id, states, ObjectType(t.object_type), TrackCategory(cat))

    tracks = [to_track(focal, TrackCategory.FOCAL_TRACK.value)]
    tracks += [
        to_track(log.tracks[tid], None) for tid in sorted(log.tracks) if tid != focal.track_id
    ]
    tracks.append(to_track(log.ego, TrackCategory.UNSCORED_TRACK.value))
    return ArgoverseScenario(
        scenario_id=window.scenario_id(log.log_id),
        timestamps_ns=log.timestamps_ns[f0:f1].copy(),
        tracks=[t for t in tracks if t is not None],
        focal_track_id=focal.track_id,
        city_name=log.city_name,
        map_id=log.map_id,
        slice_id=log.log_id,
    )


def window_columns(log: SensorLog, window: Window) -> dict[str, Any]:
    """The window's scenario as av2's table columns, built with numpy (no per-state objects).

    Same rows, values and column types as ``serialize_argoverse_scenario_parquet`` writes for
    :func:`window_scenario` (tests compare the two through av2's loader).

    Args:
        log: the sensor log.
        window: one of :func:`enumerate_windows`.

    Returns:
        Column name -> (R,) array, in av2's column order.

    Raises:
        ValueError: the focal track does not cover the window.
    """
    f0, f1 = window.start_frame, window.start_frame + NUM_TOTAL_STEPS
    focal = log.tracks[window.track_id]
    if np.count_nonzero((focal.frames >= f0) & (focal.frames < f1)) != NUM_TOTAL_STEPS:
        raise ValueError(
            f"{log.log_id}: track {window.track_id} does not cover frames {f0}..{f1 - 1}"
        )
    order = [focal] + [log.tracks[t] for t in sorted(log.tracks) if t != focal.track_id]
    order.append(log.ego)
    chunks: list[tuple[SensorTrack, NDArrayInt, int]] = []
    for t in order:
        sel = np.flatnonzero((t.frames >= f0) & (t.frames < f1))
        if len(sel) == 0:
            continue
        if t is focal:
            cat = 3  # TrackCategory.FOCAL_TRACK
        elif t is log.ego:
            cat = 1  # TrackCategory.UNSCORED_TRACK, as the AV of the forecasting dataset
        else:
            cat = _track_category(len(sel), t.object_type)
        chunks.append((t, sel, cat))
    steps = np.concatenate([t.frames[sel] - f0 for t, sel, _ in chunks]).astype(np.int64)
    n = len(steps)
    sid = window.scenario_id(log.log_id)
    ts = log.timestamps_ns[f0:f1]
    cols: dict[str, Any] = {
        "observed": steps < NUM_OBSERVED_STEPS,
        "track_id": np.concatenate(
            [np.full(len(sel), t.track_id, dtype=object) for t, sel, _ in chunks]
        ),
        "object_type": np.concatenate(
            [np.full(len(sel), t.object_type, dtype=object) for t, sel, _ in chunks]
        ),
        "object_category": np.concatenate(
            [np.full(len(sel), cat, dtype=np.int64) for _, sel, cat in chunks]
        ),
        "timestep": steps,
        "position_x": np.concatenate([t.positions[sel, 0] for t, sel, _ in chunks]),
        "position_y": np.concatenate([t.positions[sel, 1] for t, sel, _ in chunks]),
        "heading": np.concatenate([t.headings[sel] for t, sel, _ in chunks]),
        "velocity_x": np.concatenate([t.velocities[sel, 0] for t, sel, _ in chunks]),
        "velocity_y": np.concatenate([t.velocities[sel, 1] for t, sel, _ in chunks]),
        "scenario_id": np.full(n, sid, dtype=object),
        "start_timestamp": np.full(n, ts[0], dtype=np.int64),
        "end_timestamp": np.full(n, ts[-1], dtype=np.int64),
        "num_timestamps": np.full(n, len(ts), dtype=np.int64),
        "focal_track_id": np.full(n, focal.track_id, dtype=object),
        "city": np.full(n, log.city_name, dtype=object),
    }
    if log.map_id is not None:
        cols["map_id"] = np.full(n, log.map_id, dtype=np.int64)
    cols["slice_id"] = np.full(n, log.log_id, dtype=object)
    return cols


def write_scenario_columns(path: Path, columns: dict[str, Any]) -> None:
    """Write av2 scenario columns to a parquet file atomically (temp file and rename).

    Args:
        path: the ``scenario_<id>.parquet`` to write.
        columns: from :func:`window_columns`.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(
        {
            k: pa.array(v, type=pa.string()) if v.dtype == object else pa.array(v)
            for k, v in columns.items()
        }
    )
    tmp = path.parent / f".{path.name}.tmp"
    try:
        pq.write_table(table, tmp)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def forecasting_map_bytes(log: SensorLog) -> bytes:
    """The log's map as a forecasting map JSON (centerlines derived, drivable areas kept).

    Raises:
        MapFormatError: the sensor map is malformed (names file and field).
    """
    return orjson.dumps(VectorMap.from_file(log.map_path).to_json_dict())


@dataclass(frozen=True, eq=False)
class ForecastingMap:
    """The log's map as a forecasting map document, with an index to crop it per window.

    Attributes:
        doc: the full forecasting map document (:meth:`VectorMap.to_json_dict`).
        keys: (section, key) of every lane segment, drivable area and pedestrian crossing.
        tree: a ``shapely.STRtree`` over their footprints (lane polygons, area polygons,
            crossing hulls), in the order of :attr:`keys`.
    """

    doc: dict[str, Any]
    keys: tuple[tuple[str, str], ...]
    tree: Any

    @classmethod
    def from_log(cls, log: SensorLog) -> ForecastingMap:
        """Parse the log's map and index it.

        Raises:
            MapFormatError: the sensor map is malformed (names file and field).
        """
        import shapely

        vmap = VectorMap.from_file(log.map_path)
        doc = vmap.to_json_dict()
        keys: list[tuple[str, str]] = []
        geoms: list[Any] = []
        for lane_id, lane in vmap.lanes.items():
            keys.append(("lane_segments", str(lane_id)))
            geoms.append(shapely.Polygon(lane.polygon).buffer(0))
        for key, area in doc["drivable_areas"].items():
            keys.append(("drivable_areas", key))
            geoms.append(shapely.Polygon([(p["x"], p["y"]) for p in area["area_boundary"]]))
        for key, xing in doc.get("pedestrian_crossings", {}).items():
            pts = [(p["x"], p["y"]) for edge in ("edge1", "edge2") for p in xing.get(edge, [])]
            if pts:
                keys.append(("pedestrian_crossings", key))
                geoms.append(shapely.MultiPoint(pts).convex_hull)
        return cls(doc=doc, keys=tuple(keys), tree=shapely.STRtree(geoms))

    def to_bytes(self) -> bytes:
        """The full map as JSON."""
        return orjson.dumps(self.doc)

    def crop_bytes(self, points_xy: NDArrayFloat64, radius_m: float) -> bytes:
        """The map cropped to the elements within ``radius_m`` of a path, as JSON.

        Elements are kept whole (lanes, drivable areas, crossings that come within the radius),
        so successors of kept lanes may name lanes outside the crop, as in AV2 forecasting maps.

        Args:
            points_xy: (N, 2) city-frame points (the window's focal and AV positions).
            radius_m: crop radius in metres.

        Returns:
            The cropped forecasting map document as JSON.
        """
        import shapely

        pts = np.asarray(points_xy, dtype=np.float64)
        path = shapely.LineString(pts) if len(pts) > 1 else shapely.Point(pts[0])
        hits = self.tree.query(path.buffer(radius_m), predicate="intersects")
        keep: dict[str, set[str]] = {}
        for i in np.asarray(hits).tolist():
            section, key = self.keys[i]
            keep.setdefault(section, set()).add(key)
        out = dict(self.doc)
        for section in ("lane_segments", "drivable_areas", "pedestrian_crossings"):
            if section in self.doc:
                chosen = keep.get(section, set())
                out[section] = {k: v for k, v in self.doc[section].items() if k in chosen}
        return orjson.dumps(out)


def window_region(log: SensorLog, window: Window) -> NDArrayFloat64:
    """(M, 2) the focal track's and the AV's positions over a window (the map-crop path)."""
    f0, f1 = window.start_frame, window.start_frame + NUM_TOTAL_STEPS
    focal = log.tracks[window.track_id]
    sel = (focal.frames >= f0) & (focal.frames < f1)
    return np.vstack([focal.positions[sel], log.ego.positions[f0:f1]])


def write_window(
    log: SensorLog,
    window: Window,
    out_root: Path,
    map_bytes: bytes | None = None,
    use_av2_serializer: bool = False,
    map_radius_m: float | None = None,
    forecasting_map: ForecastingMap | None = None,
) -> ScenarioFiles:
    """Write one window as ``out_root/<id>/scenario_<id>.parquet`` + ``log_map_archive_<id>.json``.

    Both files are written atomically (temp file and rename). The table is written from numpy
    columns (:func:`window_columns`, about 10x faster) or, with ``use_av2_serializer``, through
    av2's ``serialize_argoverse_scenario_parquet`` of :func:`window_scenario`.

    Args:
        log: the sensor log.
        window: the window.
        out_root: output dataset root.
        map_bytes: :func:`forecasting_map_bytes` (computed when None; pass it for many windows).
        use_av2_serializer: write through av2's serializer.
        map_radius_m: crop the map to this radius around the window's focal and AV paths
            (:meth:`ForecastingMap.crop_bytes`); None writes the full log map.
        forecasting_map: the indexed map for cropping (built when None).

    Returns:
        The files written.
    """
    sid = window.scenario_id(log.log_id)
    folder = Path(out_root) / sid
    folder.mkdir(parents=True, exist_ok=True)
    parquet = folder / f"{SCENARIO_PREFIX}{sid}.parquet"
    if use_av2_serializer:
        from av2.datasets.motion_forecasting.scenario_serialization import (
            serialize_argoverse_scenario_parquet,
        )

        tmp = folder / f".{parquet.name}.tmp"
        serialize_argoverse_scenario_parquet(tmp, window_scenario(log, window))
        tmp.replace(parquet)
    else:
        write_scenario_columns(parquet, window_columns(log, window))
    map_path = folder / f"{MAP_PREFIX}{sid}.json"
    if map_radius_m is not None:
        fmap = forecasting_map if forecasting_map is not None else ForecastingMap.from_log(log)
        data = fmap.crop_bytes(window_region(log, window), map_radius_m)
    elif map_bytes is not None:
        data = map_bytes
    elif forecasting_map is not None:
        data = forecasting_map.to_bytes()
    else:
        data = forecasting_map_bytes(log)
    atomic_write_bytes(map_path, data)
    map_path.chmod(0o644)  # like the parquet file (the temp file of the atomic write is 0600)
    return ScenarioFiles(scenario_id=sid, parquet_path=parquet, map_path=map_path)


@dataclass(frozen=True)
class ConversionSummary:
    """What :func:`convert_sensor_log` did.

    Attributes:
        log_id: the log.
        num_frames: annotation sweeps in the log.
        num_tracks: annotated tracks.
        num_vehicle_tracks: vehicle tracks with at least one 110-frame window.
        num_windows: windows at the stride.
        num_written: scenarios written.
        stride: the stride.
    """

    log_id: str
    num_frames: int
    num_tracks: int
    num_vehicle_tracks: int
    num_windows: int
    num_written: int
    stride: int


def iter_convert(
    log: SensorLog,
    out_root: Path,
    windows: Sequence[Window],
    map_radius_m: float | None = None,
) -> Iterator[ScenarioFiles]:
    """Write the given windows one by one (the map is parsed and indexed once).

    Args:
        log: the sensor log.
        out_root: output dataset root.
        windows: the windows to write.
        map_radius_m: crop each map to this radius (None: the full log map).

    Yields:
        The files of each scenario written.
    """
    fmap = ForecastingMap.from_log(log)
    full = fmap.to_bytes() if map_radius_m is None else None
    for w in windows:
        yield write_window(log, w, out_root, full, map_radius_m=map_radius_m, forecasting_map=fmap)


def convert_sensor_log(
    log_dir: Path | str,
    out_root: Path | str,
    stride: int = 1,
    limit: int | None = None,
    map_radius_m: float | None = None,
) -> ConversionSummary:
    """Convert a sensor log into forecasting scenarios (module docstring).

    Args:
        log_dir: the sensor log folder.
        out_root: output dataset root (created).
        stride: frames between window starts of one track.
        limit: write at most this many windows (the first ones in order); None for all.
        map_radius_m: crop each scenario's map to this radius around the window's focal and
            AV paths (None: the full log map).

    Returns:
        Counts.

    Raises:
        SensorLogError: bad log files.
        MapFormatError: a malformed map.
    """
    log = load_sensor_log(log_dir)
    windows = enumerate_windows(log, stride)
    todo = windows if limit is None else windows[: max(limit, 0)]
    if map_radius_m is not None and not map_radius_m > 0:
        raise ValueError(f"map radius must be > 0, got {map_radius_m}")
    n = sum(1 for _ in iter_convert(log, Path(out_root), todo, map_radius_m))
    return ConversionSummary(
        log_id=log.log_id,
        num_frames=len(log.timestamps_ns),
        num_tracks=len(log.tracks),
        num_vehicle_tracks=len({w.track_id for w in windows}),
        num_windows=len(windows),
        num_written=n,
        stride=stride,
    )
