"""One evaluation scene, and AV2 scenario roots as a source of them.

An :class:`EvalScene` is what scoring needs: the focal state at t=49 (what the node receives),
the true future t=50..109 in the map frame, and the map. A :class:`SceneRef` names a scene
cheaply (path, scenario id, source log) so provenance is checked before anything is loaded,
and carries the module-level function that loads it (a bag loader lives in the ROS shell,
``trajset_ros.apps.bag_scenes``), so workers of a process pool can load it themselves.
A scene that cannot be scored raises :class:`SceneSkipError` with one of :data:`SKIP_REASONS`.
"""

from __future__ import annotations

import hashlib
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from trajset_ros.argoverse.focal import SKIP_REASONS as SCAN_SKIP_REASONS
from trajset_ros.argoverse.scan import read_scenario
from trajset_ros.argoverse.scenarios import find_scenarios, source_log_id
from trajset_ros.argoverse.scenarios import scenario_files as av2_scenario_files
from trajset_ros.argoverse.vector_map import VectorMap, map_id_from_path, read_map_bytes
from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.constants import CURRENT_STEP, NUM_FUTURE_STEPS, NUM_OBSERVED_STEPS
from trajset_ros.core.errors import TrajsetError

KIND_AV2: Final[str] = "av2"
KIND_BAG: Final[str] = "bag"

PARSED_MAPS_KEPT: Final[int] = 2
"""Parsed maps a process keeps (by content), for the windows of one log that follow."""
SKIP_NO_FUTURE: Final[str] = "no_future"
SKIP_BAD_BAG: Final[str] = "bad_bag"
SKIP_REJECTED_PREFIX: Final[str] = "rejected_"  # + the service's reject cause (e.g. off_map)
SKIP_REASONS: Final[tuple[str, ...]] = (SKIP_NO_FUTURE, *SCAN_SKIP_REASONS, SKIP_BAD_BAG)
"""Why a scene is not scored: the dataset scan's reasons (``argoverse.focal.SKIP_REASONS``), a
missing future, an unreadable bag (plus ``rejected_<cause>``: the serving core refused its
state)."""


class SceneSkipError(TrajsetError):
    """A scene that cannot be scored; ``reason`` is one of :data:`SKIP_REASONS`.

    Args:
        reason: the skip reason.
        message: one line naming the file and the fault.
    """

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True, eq=False)
class EvalScene:
    """Everything one scene's score needs.

    Attributes:
        scenario_id: the scenario id.
        log_id: the sensor log a converted window came from (None: an AV2 scenario).
        source: the file the scene was read from.
        track_id: the focal track id.
        stamp_ns: timestamp of t=49.
        position: (2,) focal position at t=49, map frame.
        yaw: focal heading at t=49, radians.
        velocity: (2,) focal velocity at t=49, map frame, m/s.
        future: (60, 2) true future t=50..109, map frame.
        vector_map: the scene's map.
        load_seconds: time taken to read the scene and parse its map.
        map_key: sha256 of the map's text (scenes of one map share its built state).
    """

    scenario_id: str
    log_id: str | None
    source: str
    track_id: str
    stamp_ns: int
    position: NDArrayFloat64
    yaw: float
    velocity: NDArrayFloat64
    future: NDArrayFloat64
    vector_map: VectorMap
    load_seconds: float = 0.0
    map_key: str = ""

    @property
    def speed(self) -> float:
        """Speed at t=49, m/s."""
        return float(np.hypot(self.velocity[0], self.velocity[1]))

    @property
    def unit(self) -> str:
        """The bootstrap unit: ``<log id>/<track id>`` of a window, else the scenario id.

        Windows of one track overlap in time, so they are resampled together.
        """
        return f"{self.log_id}/{self.track_id}" if self.log_id else self.scenario_id


@dataclass(frozen=True)
class SceneRef:
    """A scene named, not loaded.

    Attributes:
        kind: :data:`KIND_AV2` or :data:`KIND_BAG`.
        path: the scenario parquet or the bag file.
        scenario_id: the scenario id (provenance is checked on it).
        log_id: the source sensor log, when known (provenance is checked on it too).
        loader: module-level function ``SceneRef -> EvalScene`` (raises :class:`SceneSkipError`).
    """

    kind: str
    path: str
    scenario_id: str
    log_id: str | None
    loader: Callable[[SceneRef], EvalScene]

    def load(self) -> EvalScene:
        """The scene (raises :class:`SceneSkipError`)."""
        return self.loader(self)


def check_future(future: NDArrayFloat64, source: str) -> NDArrayFloat64:
    """A (60, 2) finite future, or :class:`SceneSkipError` ``no_future`` naming ``source``."""
    fut = np.asarray(future, dtype=np.float64)
    if fut.shape != (NUM_FUTURE_STEPS, 2) or not np.isfinite(fut).all():
        raise SceneSkipError(
            SKIP_NO_FUTURE,
            f"{source}: no complete true future (expected {NUM_FUTURE_STEPS} finite steps "
            f"t={NUM_OBSERVED_STEPS}..{NUM_OBSERVED_STEPS + NUM_FUTURE_STEPS - 1}, "
            f"got shape {fut.shape})",
        )
    return fut


_MAPS: OrderedDict[str, VectorMap] = OrderedDict()  # sha256 of the file -> parsed map (LRU)


def _parsed_map(path: Path) -> tuple[VectorMap, str]:
    """A map file parsed once per process and content (windows of one log share their map).

    Returns:
        The map (the same object for the same bytes: its lane graph and ground-truth area
        caches hit) and the sha256 of its bytes.

    Raises:
        MapFormatError: an unreadable, non-regular or over-budget file, or a malformed map
            (names file and field).
    """
    data = read_map_bytes(path)
    key = hashlib.sha256(data).hexdigest()
    if key in _MAPS:
        _MAPS.move_to_end(key)
        return _MAPS[key], key
    vector_map = VectorMap.from_json(data, source=str(path), map_id=map_id_from_path(path))
    _MAPS[key] = vector_map
    while len(_MAPS) > PARSED_MAPS_KEPT:
        _MAPS.popitem(last=False)
    return vector_map, key


def load_av2_scene(ref: SceneRef) -> EvalScene:
    """Load one AV2 scenario (av2-layout parquet and map) as an :class:`EvalScene`.

    The scan and skip policy is the dataset scan's (``argoverse.scan.read_scenario``): the reasons
    and their order are the builder's, the map parsed once per process and content.

    Raises:
        SceneSkipError: the scan's skip reason (unreadable scenario or map, no focal track, the
            paper's focal filter, no drivable area), or ``no_future``.
    """
    t0 = time.perf_counter()
    files = av2_scenario_files(ref.path)
    keys: dict[Path, str] = {}

    def parse(path: Path) -> VectorMap:
        vector_map, keys[path] = _parsed_map(path)
        return vector_map

    record = read_scenario(files, map_loader=parse)
    if record.skip_reason is not None:
        track_id = "" if record.focal is None else f" focal track {record.focal.track_id}:"
        raise SceneSkipError(
            record.skip_reason, record.error or f"{ref.path}:{track_id} {record.skip_reason}"
        )
    track, vector_map = record.focal, record.vector_map
    assert track is not None and vector_map is not None  # a kept record carries both
    return EvalScene(
        scenario_id=ref.scenario_id,
        log_id=ref.log_id,
        source=ref.path,
        track_id=track.track_id,
        stamp_ns=CURRENT_STEP,
        position=track.position_at_current,
        yaw=track.heading_at_current,
        velocity=track.velocity_at_current,
        future=check_future(track.future_map(), ref.path),
        vector_map=vector_map,
        load_seconds=time.perf_counter() - t0,
        map_key=keys[files.map_path],
    )


def av2_scene_refs(roots: Iterable[Path | str]) -> list[SceneRef]:
    """Every scenario under AV2 roots (``**/scenario_*.parquet``), with its source log.

    Raises:
        ScenarioError: a root that does not exist or holds no scenario (names it), or a
            window sidecar that cannot be read.
    """
    out: list[SceneRef] = []
    for root in roots:
        for files in find_scenarios(root):
            out.append(
                SceneRef(
                    kind=KIND_AV2,
                    path=str(files.parquet_path),
                    scenario_id=files.scenario_id,
                    log_id=source_log_id(files),
                    loader=load_av2_scene,
                )
            )
    return out
