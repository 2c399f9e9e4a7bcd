"""Reading an AV2 sensor-dataset log into city-frame tracks (``trajset av2 from-sensor-log``).

A sensor log holds 3-D cuboid tracks in the ego-vehicle frame at each 10 Hz sweep
(``annotations.feather``), the ego poses in the city frame (``city_SE3_egovehicle.feather``) and
the city vector map without centerlines (``map/log_map_archive_*.json``). :func:`load_sensor_log`
puts every track and the ego vehicle (the ``AV`` track) in the city frame: positions, headings
(yaw of ``city_R_ego @ ego_R_obj``) and velocities, central differences of the positions over
the track's contiguous sweeps (one-sided at the ends), in m/s. Each track gets its forecasting
object type (:data:`CATEGORY_TO_OBJECT_TYPE`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.argoverse.scenarios import MAP_PREFIX
from trajset_ros.core.array_types import NDArrayFloat64, NDArrayInt
from trajset_ros.core.errors import TrajsetError
from trajset_ros.core.geometry import yaw_from_rotations

ANNOTATIONS_FILE: Final[str] = "annotations.feather"
EGO_POSES_FILE: Final[str] = "city_SE3_egovehicle.feather"
AV_TRACK_ID: Final[str] = "AV"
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
        headings=yaw_from_rotations(ego_rot_all[idx]),
        velocities=_velocities(ego_xy_all[idx], times_s),
    )

    # Cuboids: city_T_obj = city_T_ego @ ego_T_obj.
    frame = np.searchsorted(sweeps, ann_ts)
    pose_row = idx[frame]
    ego_rot = ego_rot_all[pose_row]
    t_ego = np.stack([ann["tx_m"], ann["ty_m"], ann["tz_m"]], axis=1).astype(np.float64)
    city_xy = np.einsum("nij,nj->ni", ego_rot, t_ego)[:, :2] + ego_xy_all[pose_row]
    city_yaw = yaw_from_rotations(ego_rot @ _rotations(ann))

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
