"""The state the service builds from one map message, and the limits a map must meet.

:func:`parse_map_json` reads an AV2 map JSON document and :func:`build_map_state` builds its
:class:`MapState` (lane graph, exact drivable area, extent). Both raise nothing but
:class:`~trajset_ros.serve.causes.MapRejectedError`, with its cause: whatever the map layer
misses (a ``TypeError`` deep in a field, JSON nested too deeply, a failure while rasterizing)
becomes a refusal naming it, so a hostile map can never take the node down. A map is refused
when:

- it breaks the limits of :mod:`trajset_ros.argoverse.map_limits` (no usable drivable area, a far
  point or too large an extent: the rule the builder's scan shares);
- its drivable-area raster would take more than :data:`MAX_MAP_RASTER_BYTES` to build
  (cause ``map_too_large``; checked before anything is allocated);
- its build would break the map cost bound of :mod:`trajset_ros.argoverse.map_cost` (lanes, lane
  points, drivable-area vertices, cells searched for boundary cells, boundary pairs, union
  tests; cause ``map_too_large``), counted from the vertices before any union or raster work.
  Together with the raster bound this bounds the build's peak memory (``docs/limits.md``).

The lane graph is built here for the state alone, not through the shared cache of
``classify.lane_graph``, so the service holds at most the graphs of the maps it holds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

import orjson

from trajset_ros.argoverse.map_cost import map_cost_problem
from trajset_ros.argoverse.map_limits import map_bounds, map_problem
from trajset_ros.argoverse.vector_map import MapFormatError, VectorMap
from trajset_ros.classify.lane_graph import LaneGraph
from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.dac.exact import ExactDrivableArea
from trajset_ros.dac.margin import map_area_with_margin
from trajset_ros.dac.raster import DrivableAreaRaster
from trajset_ros.serve.causes import (
    MAP_REJECT_INVALID,
    MAP_REJECT_MALFORMED_JSON,
    MAP_REJECT_TOO_LARGE,
    MapRejectedError,
)

MAX_MAP_RASTER_BYTES: Final[int] = 256 * 2**20
"""Most memory the drivable area of one map may take (raster, states, skip code; about
0.95 km x 0.95 km at 0.1 m); a larger one is refused and the map in force stays."""
MAX_CAUSE_CHARS: Final[int] = 300
"""Longest text of an unexpected failure quoted in a refusal."""


class BuildSuperseded(Exception):  # noqa: N818 - control flow, not an error
    """Raised between build stages when a newer map has been submitted (see ``MapBuilder``)."""


@dataclass(frozen=True)
class MapState:
    """Everything built from one map; replaced as a whole.

    Attributes:
        vector_map: the parsed map.
        lane_graph: its lane graph (Algorithm 1's G).
        area: its drivable area, grown by ``dac_margin_m``: the raster, boundary cells
            decided exactly (None: DAC off). The area the service prunes against.
        bounds: (4,) xmin, ymin, xmax, ymax of its lanes and drivable areas.
        build_seconds: time taken to build graph and raster.
        dac_margin_m: the margin ``area`` is grown by (0: the strict drivable area).
    """

    vector_map: VectorMap
    lane_graph: LaneGraph
    area: ExactDrivableArea | None
    bounds: NDArrayFloat64
    build_seconds: float
    dac_margin_m: float = 0.0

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


def _unexpected(source: str, stage: str, exc: BaseException) -> MapRejectedError:
    text = f"{type(exc).__name__}: {exc}"
    if len(text) > MAX_CAUSE_CHARS:
        text = text[:MAX_CAUSE_CHARS] + "..."
    return MapRejectedError(
        f"{source}: not a usable map ({stage} failed: {text})", MAP_REJECT_INVALID
    )


def parse_map_json(data: bytes | str, source: str = "<map message>") -> VectorMap:
    """Parse an AV2 map JSON document (nothing raised but :class:`MapRejectedError`).

    Args:
        data: the JSON text.
        source: origin for error messages (the topic name).

    Returns:
        The parsed map.

    Raises:
        MapRejectedError: malformed or too deeply nested JSON (cause ``malformed_json``), or
            a document the map layer refuses or fails on (cause ``invalid_map``).
    """
    try:
        return VectorMap.from_json(data, source=source)
    except MapFormatError as exc:
        cause = (
            MAP_REJECT_MALFORMED_JSON
            if isinstance(exc.__cause__, orjson.JSONDecodeError)
            else MAP_REJECT_INVALID
        )
        raise MapRejectedError(str(exc), cause) from exc
    except RecursionError as exc:
        raise MapRejectedError(
            f"{source}: malformed JSON: nested too deeply", MAP_REJECT_MALFORMED_JSON
        ) from exc
    except Exception as exc:  # the safety net: whatever the map layer misses
        raise _unexpected(source, "parsing", exc) from exc


def check_map(
    vector_map: VectorMap, dac_enabled: bool, resolution_m: float, margin_m: float = 0.0
) -> NDArrayFloat64:
    """Check a parsed map against the limits of the module docstring.

    Args:
        vector_map: the parsed map.
        dac_enabled: whether its drivable area will be rasterized (the memory bound applies).
        resolution_m: the raster's cell size.
        margin_m: the margin the drivable area will be grown by.

    Returns:
        (4,) the map's bounds (:func:`map_bounds`).

    Raises:
        MapRejectedError: the limit it breaks, with cause ``invalid_map`` or
            ``map_too_large``.
    """
    src = vector_map.source
    problem = map_problem(vector_map)
    if problem is not None:
        raise MapRejectedError(problem.message, MAP_REJECT_INVALID)
    bounds = map_bounds(vector_map)
    if dac_enabled:
        need = ExactDrivableArea.build_bytes(vector_map.drivable_areas, resolution_m)
        if need > MAX_MAP_RASTER_BYTES:
            raise MapRejectedError(
                f"{src}: its drivable-area raster at {resolution_m:g} m would take "
                f"{need / 2**20:.0f} MiB, beyond {MAX_MAP_RASTER_BYTES / 2**20:.0f} MiB "
                f"(use a coarser raster_resolution_m or a smaller map crop)",
                MAP_REJECT_TOO_LARGE,
            )
    cost = map_cost_problem(vector_map, resolution_m, margin_m, dac_enabled)
    if cost is not None:
        raise MapRejectedError(cost, MAP_REJECT_TOO_LARGE)
    return bounds


def build_map_state(
    vector_map: VectorMap,
    dac_enabled: bool,
    resolution_m: float,
    superseded: Callable[[], bool] | None = None,
    margin_m: float = 0.0,
) -> MapState:
    """Check a map and build its lane graph, exact drivable area and extent.

    Args:
        vector_map: the parsed map.
        dac_enabled: build the drivable area (None in the state when False).
        resolution_m: the raster's cell size.
        superseded: asked between stages; True stops the build (``BuildSuperseded``).
        margin_m: grow the drivable area by this margin (``trajset_ros.dac.margin``; 0: strict).

    Returns:
        The state (not installed anywhere).

    Raises:
        MapRejectedError: a limit broken (:func:`check_map`) or any failure while building.
        BuildSuperseded: ``superseded`` said so.
    """
    t0 = time.perf_counter()

    def stage() -> None:
        if superseded is not None and superseded():
            raise BuildSuperseded

    try:
        bounds = check_map(vector_map, dac_enabled, resolution_m, margin_m)
        stage()
        graph = LaneGraph.from_map(vector_map)
        stage()
        area = map_area_with_margin(vector_map, resolution_m, margin_m) if dac_enabled else None
    except (MapRejectedError, BuildSuperseded):
        raise
    except Exception as exc:  # the safety net: a map that breaks a builder is refused
        raise _unexpected(vector_map.source, "building", exc) from exc
    return MapState(
        vector_map=vector_map,
        lane_graph=graph,
        area=area,
        bounds=bounds,
        build_seconds=time.perf_counter() - t0,
        dac_margin_m=margin_m,
    )
