"""The AV2 vector map as plain arrays (no ROS, no av2 objects): parse, validate, write.

One parser serves the map files of the dataset (``log_map_archive_*.json``) and the
``std_msgs/String`` map the node receives, so both paths see the same lanes. Forecasting maps
carry a ``centerline`` per lane; sensor-dataset maps do not, and the centerline is derived from
the lane boundaries exactly as av2 does (``compute_midpoint_line`` with 10 points).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
import orjson

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.errors import TrajsetError

LANE_TYPES: Final[frozenset[str]] = frozenset({"VEHICLE", "BIKE", "BUS"})
VEHICLE_LANE_TYPES: Final[frozenset[str]] = frozenset({"VEHICLE", "BUS"})
NUM_DERIVED_CENTERLINE_PTS: Final[int] = 10  # av2's NUM_CENTERLINE_INTERP_PTS
_REQUIRED_LANE_KEYS: Final[tuple[str, ...]] = (
    "id",
    "is_intersection",
    "lane_type",
    "left_lane_boundary",
    "right_lane_boundary",
    "successors",
)


class MapFormatError(TrajsetError):
    """A vector map that cannot be used; the message names the source and the field."""


@dataclass(frozen=True)
class LaneSegment:
    """One lane segment of an AV2 vector map.

    Attributes:
        id: lane segment id.
        lane_type: ``VEHICLE``, ``BIKE`` or ``BUS``.
        is_intersection: whether the lane lies in an intersection.
        centerline: (N, 2) centerline points in the city frame, in driving direction.
        left_boundary: (L, 2) left lane boundary.
        right_boundary: (R, 2) right lane boundary.
        successors: ids of the lanes that follow (may name lanes outside the map crop).
        predecessors: ids of the lanes that precede.
        left_neighbor_id: id of the left neighbour, if any.
        right_neighbor_id: id of the right neighbour, if any.
        left_mark_type: AV2 lane-mark type of the left boundary.
        right_mark_type: AV2 lane-mark type of the right boundary.
    """

    id: int
    lane_type: str
    is_intersection: bool
    centerline: NDArrayFloat64
    left_boundary: NDArrayFloat64
    right_boundary: NDArrayFloat64
    successors: tuple[int, ...]
    predecessors: tuple[int, ...] = ()
    left_neighbor_id: int | None = None
    right_neighbor_id: int | None = None
    left_mark_type: str = "NONE"
    right_mark_type: str = "NONE"

    @property
    def polygon(self) -> NDArrayFloat64:
        """(R + L + 1, 2) closed lane polygon: right boundary, left reversed (av2's order)."""
        return np.vstack([self.right_boundary, self.left_boundary[::-1], self.right_boundary[:1]])


@dataclass(frozen=True)
class VectorMap:
    """A parsed AV2 vector map.

    Attributes:
        map_id: a stable id: the log id of the file name, or a content hash.
        lanes: lane segments by id.
        drivable_areas: (P_i, 2) drivable-area polygons in the city frame.
        source: where the map came from (file path or topic), for error messages.
        raw: the parsed JSON document, kept to write the map out unchanged.
    """

    map_id: str
    lanes: dict[int, LaneSegment]
    drivable_areas: list[NDArrayFloat64]
    source: str = "<memory>"
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_file(cls, path: Path | str) -> VectorMap:
        """Parse a ``log_map_archive_*.json`` file.

        Args:
            path: the map file.

        Returns:
            The map; its id is the log id in the file name.

        Raises:
            MapFormatError: unreadable file, bad JSON, missing keys or NaN coordinates.
        """
        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise MapFormatError(f"{p}: cannot read map file: {exc}") from exc
        return cls.from_json(data, source=str(p), map_id=map_id_from_path(p))

    @classmethod
    def from_json(
        cls, data: bytes | str, source: str = "<memory>", map_id: str | None = None
    ) -> VectorMap:
        """Parse the JSON text of an AV2 vector map.

        Args:
            data: the JSON document.
            source: name of the origin, used in error messages.
            map_id: id to give the map; default a hash of the content.

        Returns:
            The map.

        Raises:
            MapFormatError: bad JSON, missing keys or NaN coordinates.
        """
        raw_bytes = data.encode() if isinstance(data, str) else data
        try:
            doc = orjson.loads(raw_bytes)
        except orjson.JSONDecodeError as exc:
            # Python's json writes NaN / Infinity literals, which orjson rejects: parse them so
            # that the coordinate check below names the point instead of a "malformed" file.
            try:
                doc = json.loads(raw_bytes)
            except ValueError:
                raise MapFormatError(f"{source}: malformed JSON: {exc}") from exc
        if map_id is None:
            map_id = "sha1:" + hashlib.sha1(raw_bytes).hexdigest()[:16]
        return cls.from_dict(doc, source=source, map_id=map_id)

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<memory>", map_id: str = "") -> VectorMap:
        """Build a map from a parsed AV2 map document.

        Args:
            doc: the parsed JSON object (keys ``lane_segments``, ``drivable_areas``).
            source: name of the origin, used in error messages.
            map_id: id to give the map.

        Returns:
            The map.

        Raises:
            MapFormatError: missing keys, wrong types or NaN coordinates.
        """
        if not isinstance(doc, Mapping):
            raise MapFormatError(f"{source}: the map must be a JSON object")
        for key in ("lane_segments", "drivable_areas"):
            if key not in doc:
                raise MapFormatError(f"{source}: missing key '{key}'")
            if not isinstance(doc[key], Mapping):
                raise MapFormatError(f"{source}: '{key}' must be an object keyed by id")
        batch = _PointBatch()
        pending: list[tuple[dict[str, Any], dict[str, int]]] = []
        for key, lane_doc in doc["lane_segments"].items():
            pending.append(_parse_lane(lane_doc, f"{source}: lane_segments[{key}]", batch))
        area_slots: list[int] = []
        for key, area_doc in doc["drivable_areas"].items():
            where = f"{source}: drivable_areas[{key}]"
            if not isinstance(area_doc, Mapping) or "area_boundary" not in area_doc:
                raise MapFormatError(f"{where}: missing key 'area_boundary'")
            area_slots.append(batch.add(area_doc["area_boundary"], f"{where}.area_boundary", 3))
        arrays = batch.arrays()
        lanes: dict[int, LaneSegment] = {}
        for fields, slots in pending:
            fields.update({name: arrays[slot] for name, slot in slots.items()})
            lanes[fields["id"]] = LaneSegment(**fields)
        areas = [arrays[slot] for slot in area_slots]
        return cls(map_id=map_id, lanes=lanes, drivable_areas=areas, source=source, raw=doc)

    def vehicle_lanes(self) -> dict[int, LaneSegment]:
        """Lanes usable by a vehicle (VEHICLE and BUS; never BIKE), SPEC section 3."""
        return {i: ln for i, ln in self.lanes.items() if ln.lane_type in VEHICLE_LANE_TYPES}

    def dangling_successors(self) -> list[tuple[int, int]]:
        """(lane id, successor id) pairs whose successor is not in the map crop."""
        return [
            (ln.id, s) for ln in self.lanes.values() for s in ln.successors if s not in self.lanes
        ]

    def to_json_dict(self) -> dict[str, Any]:
        """The map as an AV2 forecasting map document (with a ``centerline`` per lane).

        Returns:
            A JSON-serializable dict; ``raw`` keys other than lanes and areas are kept.
        """
        out: dict[str, Any] = {k: v for k, v in self.raw.items()}
        out.setdefault("pedestrian_crossings", {})
        out["lane_segments"] = {str(i): lane_to_json(ln) for i, ln in self.lanes.items()}
        out["drivable_areas"] = {
            str(i): {"area_boundary": points_to_json(a), "id": i}
            for i, a in enumerate(self.drivable_areas)
        }
        return out


def map_id_from_path(path: Path) -> str:
    """Log id of a ``log_map_archive_<id>[____CITY_n].json`` file name (else the stem)."""
    stem = path.stem
    if stem.startswith("log_map_archive_"):
        stem = stem[len("log_map_archive_") :]
    return stem.split("____")[0]


def points_to_json(points: NDArrayFloat64, z: float = 0.0) -> list[dict[str, float]]:
    """(N, 2) or (N, 3) points as AV2's ``[{"x":…, "y":…, "z":…}]`` list."""
    if points.shape[1] >= 3:
        return [{"x": float(p[0]), "y": float(p[1]), "z": float(p[2])} for p in points]
    return [{"x": float(p[0]), "y": float(p[1]), "z": z} for p in points]


def lane_to_json(lane: LaneSegment) -> dict[str, Any]:
    """One lane segment as an AV2 forecasting-map JSON object."""
    return {
        "id": lane.id,
        "is_intersection": lane.is_intersection,
        "lane_type": lane.lane_type,
        "centerline": points_to_json(lane.centerline),
        "left_lane_boundary": points_to_json(lane.left_boundary),
        "right_lane_boundary": points_to_json(lane.right_boundary),
        "left_lane_mark_type": lane.left_mark_type,
        "right_lane_mark_type": lane.right_mark_type,
        "successors": list(lane.successors),
        "predecessors": list(lane.predecessors),
        "left_neighbor_id": lane.left_neighbor_id,
        "right_neighbor_id": lane.right_neighbor_id,
    }


def _points(value: Any, where: str, with_z: bool = False) -> NDArrayFloat64:
    if not isinstance(value, Sequence) or isinstance(value, str | bytes) or len(value) == 0:
        raise MapFormatError(f"{where}: expected a non-empty list of points")
    try:
        if with_z:
            arr = np.array([(p["x"], p["y"], p.get("z", 0.0)) for p in value], dtype=np.float64)
        else:
            arr = np.array([(p["x"], p["y"]) for p in value], dtype=np.float64)
    except (KeyError, TypeError, ValueError) as exc:
        raise MapFormatError(f"{where}: every point needs numeric 'x' and 'y' ({exc!r})") from exc
    if not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise MapFormatError(f"{where}[{bad}]: NaN or infinite coordinate")
    return arr


class _PointBatch:
    """Collects the point lists of a map and converts them to arrays in one numpy call.

    Converting every lane's lists separately costs more than parsing the JSON; one conversion and
    one finiteness check for the whole map are several times faster, and a bad point is still
    reported with the field it sits in.
    """

    def __init__(self) -> None:
        self._rows: list[tuple[float, float]] = []
        self._spans: list[tuple[str, int, int]] = []

    def add(self, value: Any, where: str, min_points: int = 1) -> int:
        """Queue a point list; returns its slot for :meth:`arrays`."""
        if not isinstance(value, Sequence) or isinstance(value, str | bytes) or len(value) == 0:
            raise MapFormatError(f"{where}: expected a non-empty list of points")
        if len(value) < min_points:
            raise MapFormatError(f"{where}: needs {min_points} or more points")
        start = len(self._rows)
        try:
            self._rows.extend([(p["x"], p["y"]) for p in value])
        except (KeyError, TypeError) as exc:
            raise MapFormatError(f"{where}: every point needs 'x' and 'y' ({exc!r})") from exc
        self._spans.append((where, start, len(self._rows)))
        return len(self._spans) - 1

    def arrays(self) -> list[NDArrayFloat64]:
        """(N_i, 2) float64 array per slot, after checking every coordinate."""
        try:
            flat = np.array(self._rows, dtype=np.float64).reshape(-1, 2)
        except (TypeError, ValueError):
            flat = np.full((len(self._rows), 2), np.nan)
            for where, a, b in self._spans:  # find the list with a non-numeric coordinate
                _points(self._rows[a:b], where)
        finite = np.isfinite(flat).all(axis=1)
        if not finite.all():
            bad = int(np.flatnonzero(~finite)[0])
            for where, a, b in self._spans:
                if a <= bad < b:
                    raise MapFormatError(f"{where}[{bad - a}]: NaN or infinite coordinate")
        return [flat[a:b] for _, a, b in self._spans]


def _opt_id(value: Any, where: str) -> int | None:
    if value is None:
        return None
    try:
        return int(value)
    except (TypeError, ValueError) as exc:
        raise MapFormatError(f"{where}: expected an integer id or null, got {value!r}") from exc


def _parse_lane(
    lane_doc: Any, where: str, batch: _PointBatch
) -> tuple[dict[str, Any], dict[str, int]]:
    """Check one lane document; its point lists go to ``batch``.

    Returns:
        The lane's scalar fields and, per array field, its slot in ``batch``.
    """
    if not isinstance(lane_doc, Mapping):
        raise MapFormatError(f"{where}: a lane segment must be an object")
    for key in _REQUIRED_LANE_KEYS:
        if key not in lane_doc:
            raise MapFormatError(f"{where}: missing key '{key}'")
    lane_id = _opt_id(lane_doc["id"], f"{where}.id")
    if lane_id is None:
        raise MapFormatError(f"{where}.id: must not be null")
    lane_type = lane_doc["lane_type"]
    if lane_type not in LANE_TYPES:
        raise MapFormatError(f"{where}.lane_type: unknown lane type {lane_type!r}")
    is_intersection = lane_doc["is_intersection"]
    if not isinstance(is_intersection, bool):
        raise MapFormatError(f"{where}.is_intersection: expected true or false")
    succ = lane_doc["successors"]
    pred = lane_doc.get("predecessors", [])
    if not isinstance(succ, list) or not isinstance(pred, list):
        raise MapFormatError(f"{where}: 'successors' and 'predecessors' must be lists of ids")
    fields: dict[str, Any] = {
        "id": lane_id,
        "lane_type": lane_type,
        "is_intersection": is_intersection,
        "successors": tuple(int(s) for s in succ),
        "predecessors": tuple(int(s) for s in pred),
        "left_neighbor_id": _opt_id(lane_doc.get("left_neighbor_id"), f"{where}.left_neighbor_id"),
        "right_neighbor_id": _opt_id(
            lane_doc.get("right_neighbor_id"), f"{where}.right_neighbor_id"
        ),
        "left_mark_type": str(lane_doc.get("left_lane_mark_type", "NONE")),
        "right_mark_type": str(lane_doc.get("right_lane_mark_type", "NONE")),
    }
    if "centerline" in lane_doc:
        slots = {
            "left_boundary": batch.add(
                lane_doc["left_lane_boundary"], f"{where}.left_lane_boundary"
            ),
            "right_boundary": batch.add(
                lane_doc["right_lane_boundary"], f"{where}.right_lane_boundary"
            ),
            "centerline": batch.add(lane_doc["centerline"], f"{where}.centerline", 2),
        }
        return fields, slots
    # Sensor-dataset map: derive the centerline in 3-D, as av2 does, then keep x, y.
    left = _points(lane_doc["left_lane_boundary"], f"{where}.left_lane_boundary", True)
    right = _points(lane_doc["right_lane_boundary"], f"{where}.right_lane_boundary", True)
    fields.update(
        centerline=derive_centerline(left, right),
        left_boundary=left[:, :2].copy(),
        right_boundary=right[:, :2].copy(),
    )
    return fields, {}


def derive_centerline(left: NDArrayFloat64, right: NDArrayFloat64) -> NDArrayFloat64:
    """Centerline from the lane boundaries, as av2 derives it for sensor-dataset maps.

    Args:
        left: (L, 3) left boundary (x, y, z; av2 interpolates in 3-D).
        right: (R, 3) right boundary.

    Returns:
        (10, 2) midpoint line (av2 ``compute_midpoint_line``), x and y.
    """
    from av2.geometry.interpolate import compute_midpoint_line

    mid, _ = compute_midpoint_line(left, right, num_interp_pts=NUM_DERIVED_CENTERLINE_PTS)
    return np.asarray(mid[:, :2], dtype=np.float64)
