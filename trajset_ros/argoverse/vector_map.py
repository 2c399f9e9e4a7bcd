"""The AV2 vector map as plain arrays (no ROS, no av2 objects): parse, validate, write.

One parser serves the map files of the dataset (``log_map_archive_*.json``) and the
``std_msgs/String`` map the node receives, so both paths see the same lanes. Forecasting maps
carry a ``centerline`` per lane; sensor-dataset maps do not, and the centerline is derived from
the lane boundaries exactly as av2 does (``compute_midpoint_line`` with 10 points).

The parser is strict, because a map that is silently read differently gives wrong answers: ids
are JSON integers (not ``1.5``, ``true`` or ``"1"``) in the int64 range, each lane's key is its
id, no id appears twice (not even as a repeated JSON key), coordinates are JSON numbers within
:data:`MAX_ABS_COORDINATE`, and every drivable area encloses an area. Whatever is wrong raises
:class:`MapFormatError` naming the lane and the field; nothing else escapes the three
constructors.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import stat
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
import orjson

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.budget import over_budget
from trajset_ros.core.errors import TrajsetError

LANE_TYPES: Final[frozenset[str]] = frozenset({"VEHICLE", "BIKE", "BUS"})
VEHICLE_LANE_TYPES: Final[frozenset[str]] = frozenset({"VEHICLE", "BUS"})
NUM_DERIVED_CENTERLINE_PTS: Final[int] = 10  # av2's NUM_CENTERLINE_INTERP_PTS
MAX_ABS_COORDINATE: Final[float] = 1.0e7
"""Largest accepted |x|, |y|, |z| in metres (10,000 km: any city frame or UTM coordinate). A
stray point beyond it would stretch the map's extent, so that off-map poses look on the map."""
MIN_DRIVABLE_AREA_M2: Final[float] = 1.0e-6
"""A drivable-area polygon enclosing less than this (shoelace area) is refused as degenerate."""
_ID_RANGE: Final[tuple[int, int]] = (-(2**63), 2**63 - 1)
_MAX_KEY_CHARS: Final[int] = 40  # an id or key quoted in a message is cut to this length
_COUNTED_LANE_KEY: Final[bytes] = b'"successors"'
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
        return cls.from_json(read_map_bytes(p), source=str(p), map_id=map_id_from_path(p))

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
            MapFormatError: bad JSON, a repeated key, or anything :meth:`from_dict` refuses.
        """
        problem = over_budget("map_json", len(data), "the map JSON holds")
        if problem is not None:
            raise MapFormatError(f"{source}: {problem}")
        try:
            raw_bytes = data.encode() if isinstance(data, str) else bytes(data)
        except (UnicodeError, TypeError, ValueError) as exc:
            raise MapFormatError(f"{source}: the map is not UTF-8 JSON text ({exc})") from None
        try:
            doc = orjson.loads(raw_bytes)
        except orjson.JSONDecodeError as exc:
            # Python's json writes NaN / Infinity literals (and integers beyond 64 bits), which
            # orjson rejects: parse them so that the checks below name the field instead of a
            # "malformed" file.
            try:
                doc = json.loads(raw_bytes)
            except (ValueError, RecursionError):
                raise MapFormatError(f"{source}: malformed JSON: {exc}") from exc
        if map_id is None:
            map_id = "sha1:" + hashlib.sha1(raw_bytes).hexdigest()[:16]
        vector_map = cls.from_dict(doc, source=source, map_id=map_id)
        if raw_bytes.count(_COUNTED_LANE_KEY) != len(vector_map.lanes):
            _check_repeated_keys(raw_bytes, source)  # rare: only then the slow exact parse
        return vector_map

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
            MapFormatError: missing keys, wrong types, ids that are not integers or disagree
                with their key or repeat, coordinates that are not finite numbers within
                :data:`MAX_ABS_COORDINATE`, or a drivable area with no area.
        """
        try:
            return cls._from_dict(doc, source, map_id)
        except RecursionError:
            raise MapFormatError(f"{source}: the map nests too deep") from None

    @classmethod
    def _from_dict(cls, doc: Any, source: str, map_id: str) -> VectorMap:
        if not isinstance(doc, Mapping):
            raise MapFormatError(f"{source}: the map must be a JSON object")
        for key in ("lane_segments", "drivable_areas"):
            if key not in doc:
                raise MapFormatError(f"{source}: missing key '{key}'")
            if not isinstance(doc[key], Mapping):
                raise MapFormatError(f"{source}: '{key}' must be an object keyed by id")
        batch = _PointBatch()
        pending: list[tuple[dict[str, Any], dict[str, int]]] = []
        where_of: dict[int, str] = {}
        for key, lane_doc in doc["lane_segments"].items():
            where = f"{source}: lane_segments[{_short(key)}]"
            fields, slots = _parse_lane(lane_doc, where, batch)
            lane_id = fields["id"]
            if str(key) != str(lane_id):
                raise MapFormatError(f"{where}.id: {lane_id} disagrees with the lane's key")
            if lane_id in where_of:
                raise MapFormatError(f"{where}.id: lane id {lane_id} repeats {where_of[lane_id]}")
            where_of[lane_id] = f"lane_segments[{_short(key)}]"
            pending.append((fields, slots))
        area_slots: list[tuple[str, int]] = []
        for key, area_doc in doc["drivable_areas"].items():
            where = f"{source}: drivable_areas[{_short(key)}]"
            if not isinstance(area_doc, Mapping) or "area_boundary" not in area_doc:
                raise MapFormatError(f"{where}: missing key 'area_boundary'")
            slot = batch.add(area_doc["area_boundary"], f"{where}.area_boundary", 3)
            area_slots.append((f"{where}.area_boundary", slot))
        arrays = batch.arrays()
        lanes: dict[int, LaneSegment] = {}
        for fields, slots in pending:
            fields.update({name: arrays[slot] for name, slot in slots.items()})
            lanes[fields["id"]] = LaneSegment(**fields)
        areas = [arrays[slot] for _, slot in area_slots]
        for (where, _), area in zip(area_slots, areas, strict=True):
            enclosed = polygon_area(area)
            if not enclosed >= MIN_DRIVABLE_AREA_M2:
                raise MapFormatError(
                    f"{where}: the polygon encloses {enclosed:.3g} m^2 (degenerate drivable area)"
                )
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


def read_map_bytes(path: Path | str) -> bytes:
    """The bytes of a map file: a regular file within the ``map_json`` budget, read once.

    Raises:
        MapFormatError: not a regular file (a FIFO would block), larger than the budget (checked
            before reading), or unreadable; the message names the file.
    """
    p = Path(path)
    try:
        with p.open("rb") as fh:
            st = os.fstat(fh.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise MapFormatError(f"{p}: not a regular file")
            problem = over_budget("map_json", st.st_size, "the map file holds")
            if problem is not None:
                raise MapFormatError(f"{p}: {problem}")
            return fh.read()
    except OSError as exc:
        raise MapFormatError(f"{p}: cannot read map file: {exc.strerror or exc}") from exc


def map_id_from_path(path: Path) -> str:
    """Log id of a ``log_map_archive_<id>[____CITY_n].json`` file name (else the stem)."""
    stem = path.stem
    if stem.startswith("log_map_archive_"):
        stem = stem[len("log_map_archive_") :]
    return stem.split("____")[0]


def polygon_area(polygon: NDArrayFloat64) -> float:
    """Unsigned shoelace area of a polygon.

    Args:
        polygon: (N, 2) vertices (closed or not).

    Returns:
        The enclosed area in square metres (0 for fewer than 3 vertices).
    """
    if len(polygon) < 3:
        return 0.0
    x, y = polygon[:, 0] - polygon[0, 0], polygon[:, 1] - polygon[0, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _short(key: Any) -> str:
    text = str(key)
    return text if len(text) <= _MAX_KEY_CHARS else text[:_MAX_KEY_CHARS] + "..."


def _check_repeated_keys(raw_bytes: bytes, source: str) -> None:
    """Refuse a JSON object that names one key twice (a JSON parser keeps only the last)."""

    def pairs_hook(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise MapFormatError(f"{source}: key {_short(key)!r} appears twice in one object")
            seen.add(key)
        return dict(pairs)

    try:
        json.loads(raw_bytes, object_pairs_hook=pairs_hook)
    except MapFormatError:
        raise
    except (ValueError, RecursionError):  # parsed once already, so never; and harmless
        return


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
        rows: list[tuple[Any, ...]]
        if with_z:
            rows = [(p["x"], p["y"], p.get("z", 0.0)) for p in value]
        else:
            rows = [(p["x"], p["y"]) for p in value]
    except (KeyError, TypeError, AttributeError) as exc:
        raise MapFormatError(f"{where}: every point needs 'x' and 'y' ({exc!r})") from exc
    return _coordinates(rows, where, 3 if with_z else 2)


_NUMBER_TYPES: Final[frozenset[type]] = frozenset({float, int})


def _coordinates(rows: list[tuple[Any, ...]], where: str, width: int) -> NDArrayFloat64:
    """(N, width) float64 array of JSON-number rows, every value finite and in range."""
    if not _NUMBER_TYPES.issuperset(map(type, itertools.chain.from_iterable(rows))):
        for i, row in enumerate(rows):
            for name, v in zip("xyz", row, strict=False):
                if type(v) not in _NUMBER_TYPES:
                    raise MapFormatError(f"{where}[{i}].{name}: expected a number, got {v!r:.40}")
    try:
        arr = np.array(rows, dtype=np.float64).reshape(-1, width)
    except OverflowError:  # an integer beyond float64
        big = math.inf
        arr = np.array([[v if abs(v) <= MAX_ABS_COORDINATE else big for v in r] for r in rows])
        arr = arr.reshape(-1, width)
    ok = (np.abs(arr) <= MAX_ABS_COORDINATE).all(axis=1)  # False for NaN too
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        what = "NaN" if np.isnan(arr[bad]).any() else "out-of-range or infinite"
        raise MapFormatError(
            f"{where}[{bad}]: {what} coordinate {tuple(arr[bad].tolist())} "
            f"(|x|, |y|, |z| <= {MAX_ABS_COORDINATE:g} m)"
        )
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
        except (KeyError, TypeError, AttributeError) as exc:
            del self._rows[start:]
            raise MapFormatError(f"{where}: every point needs 'x' and 'y' ({exc!r})") from exc
        self._spans.append((where, start, len(self._rows)))
        return len(self._spans) - 1

    def arrays(self) -> list[NDArrayFloat64]:
        """(N_i, 2) float64 array per slot, after checking every coordinate."""
        try:
            flat = _coordinates(self._rows, "", 2)
        except MapFormatError:
            for where, a, b in self._spans:  # name the list that holds the bad coordinate
                _coordinates(self._rows[a:b], where, 2)
            raise
        return [flat[a:b] for _, a, b in self._spans]


def _lane_id(value: Any, where: str) -> int:
    """A JSON integer id in the int64 range (never a float, bool or string: no truncation)."""
    if type(value) is not int or not _ID_RANGE[0] <= value <= _ID_RANGE[1]:
        raise MapFormatError(f"{where}: expected an integer id, got {_short(repr(value))}")
    return value


def _opt_id(value: Any, where: str) -> int | None:
    return None if value is None else _lane_id(value, where)


def _id_list(value: Any, where: str) -> tuple[int, ...]:
    if not isinstance(value, list):
        raise MapFormatError(f"{where}: expected a list of lane ids")
    return tuple(_lane_id(v, f"{where}[{i}]") for i, v in enumerate(value))


def _mark_type(value: Any, where: str) -> str:
    if value is None:
        return "NONE"
    if not isinstance(value, str):
        raise MapFormatError(f"{where}: expected a lane-mark type name, got {_short(repr(value))}")
    return value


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
    lane_id = _lane_id(lane_doc["id"], f"{where}.id")
    lane_type = lane_doc["lane_type"]
    if not isinstance(lane_type, str) or lane_type not in LANE_TYPES:
        raise MapFormatError(f"{where}.lane_type: unknown lane type {_short(repr(lane_type))}")
    is_intersection = lane_doc["is_intersection"]
    if not isinstance(is_intersection, bool):
        raise MapFormatError(f"{where}.is_intersection: expected true or false")
    fields: dict[str, Any] = {
        "id": lane_id,
        "lane_type": lane_type,
        "is_intersection": is_intersection,
        "successors": _id_list(lane_doc["successors"], f"{where}.successors"),
        "predecessors": _id_list(lane_doc.get("predecessors", []), f"{where}.predecessors"),
        "left_neighbor_id": _opt_id(lane_doc.get("left_neighbor_id"), f"{where}.left_neighbor_id"),
        "right_neighbor_id": _opt_id(
            lane_doc.get("right_neighbor_id"), f"{where}.right_neighbor_id"
        ),
        "left_mark_type": _mark_type(
            lane_doc.get("left_lane_mark_type"), f"{where}.left_lane_mark_type"
        ),
        "right_mark_type": _mark_type(
            lane_doc.get("right_lane_mark_type"), f"{where}.right_lane_mark_type"
        ),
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
    try:
        centerline = derive_centerline(left, right)
    except (ValueError, TypeError, IndexError, ZeroDivisionError, FloatingPointError) as exc:
        raise MapFormatError(
            f"{where}: cannot derive the centerline from the boundaries ({exc})"
        ) from None
    fields.update(
        centerline=centerline,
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
