"""The forecasting map of a sensor log, whole or cropped around a window.

The log's map becomes a forecasting map (centerlines derived from the lane boundaries as av2
does, drivable areas kept: :meth:`VectorMap.to_json_dict`); :class:`ForecastingMap` indexes
its elements so that each window's map can be cropped to a radius around its paths.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import orjson

from trajset_ros.argoverse.sensor_log import SensorLog
from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayFloat64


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
