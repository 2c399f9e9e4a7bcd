"""Sensor-log windows: 110 consecutive frames of a vehicle track, one forecasting scenario.

Every run of 110 consecutive frames of a vehicle track gives windows (SPEC section 2): that
track is the focal track (category ``FOCAL_TRACK``, type ``vehicle``), every other track seen
in the window is an other agent with its forecasting object type, and the ego vehicle is the
``AV`` track. A track of another agent is ``SCORED_TRACK`` when it has all 110 steps and a
dynamic type, ``UNSCORED_TRACK`` with all steps otherwise, else ``TRACK_FRAGMENT``; the AV is
``UNSCORED_TRACK`` as in the forecasting dataset. Scenario ids are deterministic:
``uuid5(SCENARIO_ID_NAMESPACE, "<log id>/<track uuid>/<start>")``.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

import numpy as np

from trajset_ros.argoverse.parquet import (
    ScenarioRows,
    TrackRows,
    argoverse_scenario,
)
from trajset_ros.argoverse.sensor_log import FOCAL_OBJECT_TYPE, SensorLog, SensorLogError
from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.constants import NUM_TOTAL_STEPS
from trajset_ros.core.errors import ArgumentError

if TYPE_CHECKING:
    from av2.datasets.motion_forecasting.data_schema import ArgoverseScenario

SCENARIO_ID_NAMESPACE: Final[uuid.UUID] = uuid.UUID("6f1c3b0e-2a57-5d8e-9b43-7a2e5c1d0f64")
DYNAMIC_OBJECT_TYPES: Final[frozenset[str]] = frozenset(
    {"vehicle", "bus", "pedestrian", "cyclist", "motorcyclist"}
)
CATEGORY_FRAGMENT: Final[int] = 0  # av2 TrackCategory.TRACK_FRAGMENT
CATEGORY_UNSCORED: Final[int] = 1  # av2 TrackCategory.UNSCORED_TRACK
CATEGORY_SCORED: Final[int] = 2  # av2 TrackCategory.SCORED_TRACK
CATEGORY_FOCAL: Final[int] = 3  # av2 TrackCategory.FOCAL_TRACK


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
        raise ArgumentError("stride", f"must be >= 1, got {stride}")
    out: list[Window] = []
    for tid in sorted(log.tracks):
        track = log.tracks[tid]
        if track.object_type != FOCAL_OBJECT_TYPE:
            continue
        for start, length in track.runs():
            for f0 in range(start, start + length - NUM_TOTAL_STEPS + 1, stride):
                out.append(Window(tid, f0))
    return out


def track_category(n_steps: int, object_type: str) -> int:
    """av2 TrackCategory value of an other agent in a window.

    ``SCORED_TRACK`` (2): all 110 steps and a dynamic type; ``UNSCORED_TRACK`` (1): all 110
    steps; ``TRACK_FRAGMENT`` (0): fewer.
    """
    if n_steps < NUM_TOTAL_STEPS:
        return CATEGORY_FRAGMENT
    return CATEGORY_SCORED if object_type in DYNAMIC_OBJECT_TYPES else CATEGORY_UNSCORED


def window_rows(log: SensorLog, window: Window) -> ScenarioRows:
    """The window's scenario as arrays, ready for :mod:`trajset_ros.argoverse.parquet`.

    Args:
        log: the sensor log.
        window: one of :func:`enumerate_windows`.

    Returns:
        The scenario: focal track first, then other agents (by id), then the ``AV`` track;
        steps are frames minus the window's start.

    Raises:
        ValueError: the focal track does not cover the window.
    """
    f0, f1 = window.start_frame, window.start_frame + NUM_TOTAL_STEPS
    focal = log.tracks[window.track_id]
    if np.count_nonzero((focal.frames >= f0) & (focal.frames < f1)) != NUM_TOTAL_STEPS:
        raise SensorLogError(
            f"{log.log_id}: track {window.track_id} does not cover frames {f0}..{f1 - 1}"
        )
    order = [focal] + [log.tracks[t] for t in sorted(log.tracks) if t != focal.track_id]
    order.append(log.ego)
    tracks: list[TrackRows] = []
    for t in order:
        sel = np.flatnonzero((t.frames >= f0) & (t.frames < f1))
        if len(sel) == 0:
            continue
        if t is focal:
            cat = CATEGORY_FOCAL
        elif t is log.ego:
            cat = CATEGORY_UNSCORED  # as the AV of the forecasting dataset
        else:
            cat = track_category(len(sel), t.object_type)
        tracks.append(
            TrackRows(
                track_id=t.track_id,
                object_type=t.object_type,
                category=cat,
                timesteps=(t.frames[sel] - f0).astype(np.int64),
                positions=t.positions[sel],
                headings=t.headings[sel],
                velocities=t.velocities[sel],
            )
        )
    return ScenarioRows(
        scenario_id=window.scenario_id(log.log_id),
        timestamps_ns=log.timestamps_ns[f0:f1].copy(),
        focal_track_id=focal.track_id,
        city_name=log.city_name,
        tracks=tuple(tracks),
        map_id=log.map_id,
        slice_id=log.log_id,
    )


def window_scenario(log: SensorLog, window: Window) -> ArgoverseScenario:
    """The AV2 forecasting scenario of one window (av2 objects, ready to serialize).

    Raises:
        ValueError: the focal track does not cover the window.
    """
    return argoverse_scenario(window_rows(log, window))


def window_region(log: SensorLog, window: Window) -> NDArrayFloat64:
    """(M, 2) the focal track's and the AV's positions over a window (the map-crop path)."""
    f0, f1 = window.start_frame, window.start_frame + NUM_TOTAL_STEPS
    focal = log.tracks[window.track_id]
    sel = (focal.frames >= f0) & (focal.frames < f1)
    return np.vstack([focal.positions[sel], log.ego.positions[f0:f1]])
