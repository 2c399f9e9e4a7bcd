"""Small AV2 scenarios and maps written with av2's own serializer, for tests of the data layer."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def write_scenario(
    folder: Path,
    scenario_id: str,
    seed: int = 0,
    focal_type: str = "vehicle",
    focal_steps: Sequence[int] = range(110),
    num_others: int = 3,
    with_map: bool = True,
) -> Path:
    """Write ``folder/scenario_<id>.parquet`` (+ map) through av2's serializer; return the path."""
    from av2.datasets.motion_forecasting.data_schema import (
        ArgoverseScenario,
        ObjectState,
        ObjectType,
        Track,
        TrackCategory,
    )
    from av2.datasets.motion_forecasting.scenario_serialization import (
        serialize_argoverse_scenario_parquet,
    )

    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)

    def track(track_id: str, obj: str, cat: int, steps: Sequence[int]) -> Track:
        start = rng.uniform(-100, 100, size=2)
        heading = rng.uniform(-np.pi, np.pi)
        speed = rng.uniform(0, 15)
        vel = speed * np.array([np.cos(heading), np.sin(heading)])
        states = [
            ObjectState(
                observed=t < 50,
                timestep=t,
                position=(float(start[0] + 0.1 * t * vel[0]), float(start[1] + 0.1 * t * vel[1])),
                heading=float(heading + rng.normal(scale=0.01)),
                velocity=(float(vel[0]), float(vel[1])),
            )
            for t in steps
        ]
        return Track(track_id, states, ObjectType(obj), TrackCategory(cat))

    tracks = [track("focal-1", focal_type, 3, focal_steps)]
    tracks += [track(f"other-{i}", "pedestrian", 1, range(110)) for i in range(num_others)]
    tracks.append(track("AV", "vehicle", 1, range(110)))
    start_ns = 315_000_000_000_000_000 + seed * 1_000_000_000
    scenario = ArgoverseScenario(
        scenario_id=scenario_id,
        timestamps_ns=np.arange(110, dtype=np.int64) * 100_000_000 + start_ns,
        tracks=tracks,
        focal_track_id="focal-1",
        city_name="pittsburgh",
        map_id=None,
        slice_id=None,
    )
    path = folder / f"scenario_{scenario_id}.parquet"
    serialize_argoverse_scenario_parquet(path, scenario)
    if with_map:
        (folder / f"log_map_archive_{scenario_id}.json").write_text(json.dumps(small_map(seed)))
    return path


def _pts(arr: np.ndarray) -> list[dict[str, float]]:  # type: ignore[type-arg]
    return [{"x": float(x), "y": float(y), "z": 0.0} for x, y in arr]


def small_map(seed: int = 0) -> dict[str, Any]:
    """A forecasting-style map: a road of 3 lanes, an intersection lane, a bike lane."""
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-50, 50)
    lanes: dict[str, Any] = {}
    for k, (lane_id, dy, lane_type, inter) in enumerate(
        [(10, 0.0, "VEHICLE", False), (11, 3.5, "VEHICLE", False), (12, 7.0, "BIKE", False)]
    ):
        xs = np.linspace(x0, x0 + 30.0, 5)
        center = np.stack([xs, np.full(5, dy)], axis=1)
        lanes[str(lane_id)] = {
            "id": lane_id,
            "is_intersection": inter,
            "lane_type": lane_type,
            "centerline": _pts(center),
            "left_lane_boundary": _pts(center + np.array([0.0, 1.75])),
            "right_lane_boundary": _pts(center - np.array([0.0, 1.75])),
            "left_lane_mark_type": "DASHED_WHITE",
            "right_lane_mark_type": "SOLID_WHITE",
            "successors": [20 + k] if k < 2 else [],
            "predecessors": [],
            "left_neighbor_id": lane_id + 1 if k < 1 else None,
            "right_neighbor_id": lane_id - 1 if k == 1 else None,
        }
    ang = np.linspace(-np.pi / 2, 0, 6)
    center = np.stack([x0 + 30 + 10 * np.cos(ang), 10 + 10 * np.sin(ang)], axis=1)
    normal = np.stack([-np.sin(ang), np.cos(ang)], axis=1)
    lanes["20"] = {
        "id": 20,
        "is_intersection": True,
        "lane_type": "VEHICLE",
        "centerline": _pts(center),
        "left_lane_boundary": _pts(center - 1.75 * normal),
        "right_lane_boundary": _pts(center + 1.75 * normal),
        "left_lane_mark_type": "NONE",
        "right_lane_mark_type": "NONE",
        "successors": [999],  # dangling: outside the crop
        "predecessors": [10],
        "left_neighbor_id": None,
        "right_neighbor_id": None,
    }
    area = np.array([[x0 - 1, -3], [x0 + 45, -3], [x0 + 45, 25], [x0 - 1, 25]])
    return {
        "pedestrian_crossings": {},
        "lane_segments": lanes,
        "drivable_areas": {"1": {"area_boundary": _pts(area), "id": 1}},
    }
