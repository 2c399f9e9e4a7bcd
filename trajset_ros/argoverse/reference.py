"""Reference readers of AV2 scenarios, for tests: av2's own loader, and exact comparison.

:func:`load_focal_track_av2` reads a focal track through av2's
``load_argoverse_scenario_parquet`` (it builds an object per state: about 20x slower than
:func:`trajset_ros.argoverse.scenarios.load_focal_track`, which tests check against it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trajset_ros.argoverse.focal import FocalTrack
from trajset_ros.argoverse.scenarios import NoFocalTrackError, ScenarioError, ScenarioFiles


def load_focal_track_av2(files: ScenarioFiles | Path | str) -> FocalTrack:
    """Read a scenario's focal track through av2's ``load_argoverse_scenario_parquet``.

    The reference path for :func:`trajset_ros.argoverse.scenarios.load_focal_track`.

    Args:
        files: the scenario, or its ``scenario_<id>.parquet`` path.

    Returns:
        The focal track.

    Raises:
        ScenarioError: the file cannot be loaded or has no focal track.
    """
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )

    path = files.parquet_path if isinstance(files, ScenarioFiles) else Path(files)
    try:
        scenario = load_argoverse_scenario_parquet(path)
    except FileNotFoundError as exc:
        raise ScenarioError(f"{path}: scenario file not found") from exc
    except Exception as exc:  # av2/pandas/pyarrow raise many kinds on a bad file
        raise ScenarioError(f"{path}: av2 cannot load the scenario: {exc!r}") from exc
    track = next((t for t in scenario.tracks if t.track_id == scenario.focal_track_id), None)
    if track is None:
        raise NoFocalTrackError(f"{path}: focal_track_id {scenario.focal_track_id!r} has no track")
    states = sorted(track.object_states, key=lambda s: s.timestep)
    return FocalTrack(
        scenario_id=str(scenario.scenario_id),
        track_id=str(track.track_id),
        object_type=str(track.object_type.value),
        city_name=str(scenario.city_name),
        timesteps=np.array([s.timestep for s in states], dtype=np.int64),
        positions=np.array([s.position for s in states], dtype=np.float64).reshape(-1, 2),
        headings=np.array([s.heading for s in states], dtype=np.float64),
        velocities=np.array([s.velocity for s in states], dtype=np.float64).reshape(-1, 2),
    )


def same_focal_track(a: FocalTrack, b: FocalTrack) -> bool:
    """Whether two focal tracks hold identical ids, types and arrays (bit for bit)."""
    return (
        (a.scenario_id, a.track_id, a.object_type, a.city_name)
        == (b.scenario_id, b.track_id, b.object_type, b.city_name)
        and np.array_equal(a.timesteps, b.timesteps)
        and np.array_equal(a.positions, b.positions)
        and np.array_equal(a.headings, b.headings)
        and np.array_equal(a.velocities, b.velocities)
    )
