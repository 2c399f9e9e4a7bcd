"""Hostile and careless map messages made from the real fixture map (tests, probes, benches).

:func:`square_map_json` gives the fixture's lanes with one drivable square of a chosen side (a
2 km square is the stall probe of issue 16); :func:`many_lanes_map_json` a large distinct map
(the fixture's lanes copied ``copies`` times under new ids); :func:`mutated_map_json` one
random corruption of the fixture's JSON (a fuzz case: wrong types, missing keys, huge or
non-finite numbers, duplicate ids, deep nesting, truncation).
"""

from __future__ import annotations

import copy
import json
from typing import Any, Final

import numpy as np
import orjson

from trajset_ros.argoverse.vector_map import VectorMap

HOSTILE_VALUES: Final[tuple[Any, ...]] = (
    None, True, False, "", " ", "x", "1.5", 1.5, -1, 0, 10**30, 1e308, -1e308, [], {}, [[1]],
    {"x": 1}, "NaN", [None], 2**63,
)  # fmt: skip
"""Values a fuzz case puts where a field was."""


def fixture_doc(vector_map: VectorMap) -> dict[str, Any]:
    """The map as a JSON-ready AV2 document (pedestrian crossings dropped)."""
    doc = vector_map.to_json_dict()
    doc["pedestrian_crossings"] = {}
    return doc


def square_map_json(vector_map: VectorMap, side_m: float) -> bytes:
    """The map's lanes with one drivable square of ``side_m`` metres centred on its lanes."""
    doc = fixture_doc(vector_map)
    pts = np.vstack([ln.centerline for ln in vector_map.lanes.values()])
    cx, cy = ((pts.min(axis=0) + pts.max(axis=0)) / 2.0).tolist()
    h = side_m / 2.0
    ring = [(cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h)]
    boundary = [{"x": x, "y": y, "z": 0.0} for x, y in ring]
    doc["drivable_areas"] = {"1": {"area_boundary": boundary, "id": 1}}
    return orjson.dumps(doc)


def _lanes_centre(vector_map: VectorMap) -> tuple[float, float]:
    pts = np.vstack([ln.centerline for ln in vector_map.lanes.values()])
    cx, cy = ((pts.min(axis=0) + pts.max(axis=0)) / 2.0).tolist()
    return float(cx), float(cy)


def _with_areas(vector_map: VectorMap, rings: list[np.ndarray]) -> bytes:
    doc = fixture_doc(vector_map)
    doc["drivable_areas"] = {
        str(k + 1): {
            "area_boundary": [{"x": float(x), "y": float(y), "z": 0.0} for x, y in ring],
            "id": k + 1,
        }
        for k, ring in enumerate(rings)
    }
    return orjson.dumps(doc)


def star_map_json(vector_map: VectorMap, spikes: int = 2000, box_m: float = 880.0) -> bytes:
    """The map's lanes with one star-shaped drivable area: ``spikes`` spikes in a ``box_m`` box.

    Issue 27's map: 2,000 spikes from an inner radius of 1 m to ``box_m / 2`` (a 304 kB JSON):
    its raster passes the memory check, but its long slanted edges cost the boundary-cell
    search hours of cells and GBs of index.
    """
    cx, cy = _lanes_centre(vector_map)
    angles = np.arange(2 * spikes) * (np.pi / spikes)
    radius = np.where(np.arange(2 * spikes) % 2 == 0, box_m / 2.0, 1.0)
    ring = np.column_stack([cx + radius * np.cos(angles), cy + radius * np.sin(angles)])
    return _with_areas(vector_map, [np.round(ring, 2)])


def overlapping_squares_map_json(
    vector_map: VectorMap, count: int = 500, side_m: float = 800.0, spread_m: float = 100.0
) -> bytes:
    """The map's lanes with ``count`` overlapping drivable squares of ``side_m``.

    Issue 27's map: 500 squares of 800 m (a 192 kB JSON), their centres spread over
    ``spread_m``: every boundary cell lies in every square's box.
    """
    cx, cy = _lanes_centre(vector_map)
    rng = np.random.default_rng(27)
    h = side_m / 2.0
    rings = []
    for ox, oy in rng.uniform(-spread_m / 2, spread_m / 2, size=(count, 2)):
        x, y = cx + ox, cy + oy
        rings.append(
            np.round(np.array([(x - h, y - h), (x + h, y - h), (x + h, y + h), (x - h, y + h)]), 2)
        )
    return _with_areas(vector_map, rings)


def many_lanes_map_json(vector_map: VectorMap, copies: int, tag: int) -> bytes:
    """A distinct map of ``copies`` copies of the fixture's lanes, ids offset per copy.

    Each copy is moved by ``tag * 1e-3`` m, so maps of different ``tag`` differ in content.
    """
    doc = fixture_doc(vector_map)
    lanes: dict[str, Any] = {}
    step = 10 ** (len(str(max(int(k) for k in doc["lane_segments"]))) + 1)
    for c in range(copies):
        for lane in doc["lane_segments"].values():
            new = copy.deepcopy(lane)
            off = c * step
            new["id"] = int(lane["id"]) + off
            new["successors"] = [int(s) + off for s in lane["successors"]]
            new["predecessors"] = [int(s) + off for s in lane.get("predecessors", [])]
            for key in ("centerline", "left_lane_boundary", "right_lane_boundary"):
                new[key] = [{**p, "x": p["x"] + tag * 1e-3} for p in lane[key]]
            lanes[str(new["id"])] = new
    doc["lane_segments"] = lanes
    return orjson.dumps(doc)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out.extend(_paths(v, (*prefix, k)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.extend(_paths(v, (*prefix, i)))
    return out


def mutated_map_json(doc: dict[str, Any], rng: np.random.Generator) -> bytes:
    """One random corruption of a map document (a fuzz case for ``load_map_json``).

    Args:
        doc: a valid map document (:func:`fixture_doc`); not modified.
        rng: the random source.

    Returns:
        The corrupted JSON bytes.
    """
    raw = orjson.dumps(doc)
    kind = int(rng.integers(0, 8))
    if kind == 0:  # deep nesting
        depth = int(rng.choice([100, 1000, 5000, 100_000]))
        return (
            b"[" * depth + b"]" * depth
            if rng.random() < 0.5
            else b'{"a":' * depth + b"1" + b"}" * depth
        )
    if kind == 1:  # truncated text
        return raw[: int(rng.integers(0, len(raw)))]
    d = orjson.loads(raw)  # a deep copy
    paths = _paths(d)[1:]
    path = paths[int(rng.integers(0, len(paths)))]
    parent: Any = d
    for p in path[:-1]:
        parent = parent[p]
    last = path[-1]
    if kind == 2 and isinstance(parent, dict):  # a key removed
        del parent[last]
    elif kind == 3:  # a point far away (absurd extent)
        lanes = list(d["lane_segments"].values())
        lane = lanes[int(rng.integers(0, len(lanes)))]
        lane["left_lane_boundary"][0]["x"] = float(rng.choice([1e308, -1e308, 1e30, 1e9]))
    elif kind == 4:  # a zero-area or degenerate drivable area
        for area in d["drivable_areas"].values():
            p0 = area["area_boundary"][0]
            area["area_boundary"] = [dict(p0), dict(p0), dict(p0)]
    elif kind == 5:  # a duplicate lane under another key
        lanes = d["lane_segments"]
        key = list(lanes)[int(rng.integers(0, len(lanes)))]
        lanes[key + "0"] = copy.deepcopy(lanes[key])
    else:  # a value replaced by a hostile one
        parent[last] = copy.deepcopy(HOSTILE_VALUES[int(rng.integers(0, len(HOSTILE_VALUES)))])
    try:
        return orjson.dumps(d, option=orjson.OPT_NON_STR_KEYS)
    except orjson.JSONEncodeError:  # an integer beyond 64 bits: Python's json writes it
        return json.dumps(d).encode()
