"""Writing AV2 motion-forecasting scenario tables (``scenario_<id>.parquet``), no ROS.

A scenario to write is a :class:`ScenarioRows`: its tracks as arrays plus the scenario fields.
Three writers, all in av2's schema (``serialize_argoverse_scenario_parquet``), all atomic:

- ``av2``: av2's own serializer of :func:`argoverse_scenario` (the reference);
- ``fast``: the ``pandas.DataFrame`` av2's serializer builds, built column-wise, written with
  ``to_parquet``: the same bytes as ``av2`` without av2's per-state objects;
- ``arrow``: the columns of :func:`scenario_columns` written straight from numpy with pyarrow
  (no pandas metadata: loads identically with av2's loader, other bytes).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64, NDArrayInt
from trajset_ros.core.atomic_io import atomic_output
from trajset_ros.core.constants import NUM_OBSERVED_STEPS
from trajset_ros.core.errors import ArgumentError

if TYPE_CHECKING:
    from av2.datasets.motion_forecasting.data_schema import ArgoverseScenario

WRITER_AV2: Final[str] = "av2"
WRITER_FAST: Final[str] = "fast"
WRITER_ARROW: Final[str] = "arrow"
WRITERS: Final[tuple[str, ...]] = (WRITER_AV2, WRITER_FAST, WRITER_ARROW)
_STRING_TRACK_COLUMNS: Final[tuple[str, ...]] = ("track_id", "object_type")


@dataclass(frozen=True, eq=False)
class TrackRows:
    """One track of a scenario to write.

    Attributes:
        track_id: the track id.
        object_type: av2 ``ObjectType`` value.
        category: av2 ``TrackCategory`` value (0 fragment, 1 unscored, 2 scored, 3 focal).
        timesteps: (n,) int64 timesteps, ascending.
        positions: (n, 2) float64 positions, metres.
        headings: (n,) float64 headings, radians.
        velocities: (n, 2) float64 velocities, m/s.
    """

    track_id: str
    object_type: str
    category: int
    timesteps: NDArrayInt
    positions: NDArrayFloat64
    headings: NDArrayFloat64
    velocities: NDArrayFloat64


@dataclass(frozen=True, eq=False)
class ScenarioRows:
    """A scenario to write: its tracks (focal first by convention) and scenario fields.

    Attributes:
        scenario_id: the scenario id.
        timestamps_ns: (110,) int64 timestamps of the steps.
        focal_track_id: the focal track's id.
        city_name: AV2 city name.
        tracks: the tracks, in table order.
        map_id: the city map id, or None (then the column is left out, as av2 does).
        slice_id: the log slice id, or None (likewise).
    """

    scenario_id: str
    timestamps_ns: NDArrayInt
    focal_track_id: str
    city_name: str
    tracks: tuple[TrackRows, ...]
    map_id: int | None = None
    slice_id: str | None = None


def track_columns(rows: ScenarioRows) -> dict[str, Any]:
    """The per-state columns (av2's ``_convert_tracks_to_tabular_format``), from numpy.

    Returns:
        Column name -> (R,) array for the 10 track columns, R the number of states; string
        columns are object arrays.
    """
    tracks = rows.tracks
    sizes = [len(t.timesteps) for t in tracks]
    steps = np.concatenate([t.timesteps for t in tracks]).astype(np.int64)
    pos = np.concatenate([t.positions for t in tracks])
    vel = np.concatenate([t.velocities for t in tracks])
    return {
        "observed": steps < NUM_OBSERVED_STEPS,
        "track_id": np.repeat(np.array([t.track_id for t in tracks], dtype=object), sizes),
        "object_type": np.repeat(np.array([t.object_type for t in tracks], dtype=object), sizes),
        "object_category": np.repeat(np.array([t.category for t in tracks], dtype=np.int64), sizes),
        "timestep": steps,
        "position_x": pos[:, 0],
        "position_y": pos[:, 1],
        "heading": np.concatenate([t.headings for t in tracks]),
        "velocity_x": vel[:, 0],
        "velocity_y": vel[:, 1],
    }


def _scenario_values(rows: ScenarioRows) -> dict[str, Any]:
    """The per-scenario columns' values, in av2's column order."""
    ts = rows.timestamps_ns
    values: dict[str, Any] = {
        "scenario_id": rows.scenario_id,
        "start_timestamp": ts[0],
        "end_timestamp": ts[-1],
        "num_timestamps": len(ts),
        "focal_track_id": rows.focal_track_id,
        "city": rows.city_name,
    }
    if rows.map_id is not None:
        values["map_id"] = rows.map_id
    if rows.slice_id is not None:
        values["slice_id"] = rows.slice_id
    return values


def scenario_columns(rows: ScenarioRows) -> dict[str, Any]:
    """Every column of the scenario table, each (R,), in av2's column order.

    Same rows, values and column types as ``serialize_argoverse_scenario_parquet`` writes for
    :func:`argoverse_scenario` (tests compare the two through av2's loader).
    """
    cols = track_columns(rows)
    n = len(cols["timestep"])
    for name, value in _scenario_values(rows).items():
        dtype = object if isinstance(value, str) else np.int64
        cols[name] = np.full(n, value, dtype=dtype)
    return cols


def scenario_frame(rows: ScenarioRows) -> Any:
    """The ``pandas.DataFrame`` av2's serializer builds for the scenario, built column-wise.

    Same columns, order, dtypes and index as ``serialize_argoverse_scenario_parquet``, so
    ``to_parquet`` writes the same bytes (tested).
    """
    import pandas as pd

    df = pd.DataFrame(track_columns(rows))
    for key in _STRING_TRACK_COLUMNS:
        df[key] = df[key].astype("str")
    for name, value in _scenario_values(rows).items():
        df[name] = value
    return df


def argoverse_scenario(rows: ScenarioRows) -> ArgoverseScenario:
    """The scenario as av2 objects (``ArgoverseScenario``), ready for av2's serializer."""
    from av2.datasets.motion_forecasting.data_schema import (
        ArgoverseScenario,
        ObjectState,
        ObjectType,
        Track,
        TrackCategory,
    )

    tracks = []
    for tr in rows.tracks:
        steps = tr.timesteps.astype(np.int64).tolist()
        pos, hd, vel = tr.positions.tolist(), tr.headings.tolist(), tr.velocities.tolist()
        states = [
            ObjectState(
                observed=k < NUM_OBSERVED_STEPS,
                timestep=k,
                position=(p[0], p[1]),
                heading=h,
                velocity=(v[0], v[1]),
            )
            for k, p, h, v in zip(steps, pos, hd, vel, strict=True)
        ]
        tracks.append(
            Track(
                track_id=tr.track_id,
                object_states=states,
                object_type=ObjectType(tr.object_type),
                category=TrackCategory(tr.category),
            )
        )
    return ArgoverseScenario(
        scenario_id=rows.scenario_id,
        timestamps_ns=np.array(rows.timestamps_ns, dtype=np.int64),
        tracks=tracks,
        focal_track_id=rows.focal_track_id,
        city_name=rows.city_name,
        map_id=rows.map_id,
        slice_id=rows.slice_id,
    )


def _write_av2(path: Path, rows: ScenarioRows) -> None:
    from av2.datasets.motion_forecasting.scenario_serialization import (
        serialize_argoverse_scenario_parquet,
    )

    serialize_argoverse_scenario_parquet(path, argoverse_scenario(rows))


def _write_fast(path: Path, rows: ScenarioRows) -> None:
    scenario_frame(rows).to_parquet(path)


def _write_arrow(path: Path, rows: ScenarioRows) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(
        {
            k: pa.array(v, type=pa.string()) if v.dtype == object else pa.array(v)
            for k, v in scenario_columns(rows).items()
        }
    )
    pq.write_table(table, path)


_WRITE: Final[dict[str, Callable[[Path, ScenarioRows], None]]] = {
    WRITER_AV2: _write_av2,
    WRITER_FAST: _write_fast,
    WRITER_ARROW: _write_arrow,
}


def write_scenario_parquet(path: Path, rows: ScenarioRows, writer: str = WRITER_FAST) -> None:
    """Write a scenario table atomically (``core.atomic_io.atomic_output``: temp file, rename).

    No fsync: scenario files are bulk data that can be remade (synthetic scenes, converted
    sensor logs); the write is still atomic against a killed process.

    Args:
        path: the ``scenario_<id>.parquet`` to write.
        rows: the scenario.
        writer: one of :data:`WRITERS` (module docstring).

    Raises:
        ValueError: unknown writer.
    """
    write = _WRITE.get(writer)
    if write is None:
        raise ArgumentError("writer", f"unknown writer {writer!r}; expected one of {WRITERS}")
    with atomic_output(path, fsync=False) as tmp:
        write(tmp, rows)
