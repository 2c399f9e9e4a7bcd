"""Finding and reading AV2 motion-forecasting scenarios (SPEC section 2), no ROS.

:func:`find_scenarios` finds a dataset's scenario files; :func:`load_focal_track` reads a
focal track fast (pyarrow reads only the columns it needs into numpy; tests check it against
av2's own loader, :func:`trajset_ros.argoverse.reference.load_focal_track_av2`), and
:func:`read_scenario_columns` is the shared column reader (the bag converter reads every track
with it). Dataset scans and their skip policy are in :mod:`trajset_ros.argoverse.scan`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from trajset_ros.argoverse.focal import FocalTrack
from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.budget import over_budget
from trajset_ros.core.errors import TrajsetError

SCENARIO_GLOB: Final[str] = "**/scenario_*.parquet"
SCENARIO_PREFIX: Final[str] = "scenario_"
MAP_PREFIX: Final[str] = "log_map_archive_"
# Sidecar of a scenario converted from a sensor log (``trajset av2 from-sensor-log``): the log
# it came from. Windows of one log overlap in time, so train/test splits go by log.
WINDOW_META_PREFIX: Final[str] = "window_meta_"

# Columns of av2's scenario table (``serialize_argoverse_scenario_parquet``).
TRACK_COLUMNS: Final[tuple[str, ...]] = (
    "observed",
    "track_id",
    "object_type",
    "object_category",
    "timestep",
    "position_x",
    "position_y",
    "heading",
    "velocity_x",
    "velocity_y",
)
METADATA_COLUMNS: Final[tuple[str, ...]] = (
    "scenario_id",
    "start_timestamp",
    "end_timestamp",
    "num_timestamps",
    "focal_track_id",
    "city",
)
FOCAL_COLUMNS: Final[tuple[str, ...]] = (
    "track_id",
    "object_type",
    "timestep",
    "position_x",
    "position_y",
    "heading",
    "velocity_x",
    "velocity_y",
    "focal_track_id",
    "scenario_id",
    "city",
)


class ScenarioError(TrajsetError):
    """A scenario that cannot be read; the message names the file and the field."""


class NoFocalTrackError(ScenarioError):
    """The scenario's ``focal_track_id`` names no rows of the table."""


@dataclass(frozen=True)
class ScenarioFiles:
    """The files of one AV2 forecasting scenario.

    Attributes:
        scenario_id: the id in the file name ``scenario_<id>.parquet``.
        parquet_path: the scenario table.
        map_path: the ``log_map_archive_*.json`` beside it (the expected
            ``log_map_archive_<id>.json`` when there is none: see :attr:`has_map`).
    """

    scenario_id: str
    parquet_path: Path
    map_path: Path

    @property
    def has_map(self) -> bool:
        """Whether the map file exists."""
        return self.map_path.is_file()


def scenario_files(parquet_path: Path | str) -> ScenarioFiles:
    """The :class:`ScenarioFiles` of one ``scenario_<id>.parquet``.

    The map is ``log_map_archive_<id>.json`` in the same folder, else the only
    ``log_map_archive_*.json`` there.

    Args:
        parquet_path: the scenario table.

    Returns:
        The scenario's files (the map may be missing).
    """
    p = Path(parquet_path)
    stem = p.stem
    scenario_id = stem[len(SCENARIO_PREFIX) :] if stem.startswith(SCENARIO_PREFIX) else stem
    map_path = p.parent / f"{MAP_PREFIX}{scenario_id}.json"
    if not map_path.is_file():
        others = sorted(p.parent.glob(f"{MAP_PREFIX}*.json"))
        if len(others) == 1:
            map_path = others[0]
    return ScenarioFiles(scenario_id=scenario_id, parquet_path=p, map_path=map_path)


def scenario_paths(root: Path) -> tuple[list[Path], list[str]]:
    """Every ``scenario_*.parquet`` under ``root``, following symlinked folders, sorted.

    AV2 splits are often assembled from symlinked scene folders, so links are followed; a
    folder reached twice (a link loop, two links to one scene) is searched once.

    Returns:
        The files found, and the folders that could not be read (``path: why``).
    """
    found: list[Path] = []
    unreadable: list[str] = []
    seen: set[tuple[int, int]] = set()

    def onerror(exc: OSError) -> None:
        unreadable.append(f"{exc.filename}: {exc.strerror or exc}")

    for folder, subfolders, files in os.walk(root, onerror=onerror, followlinks=True):
        try:
            st = os.stat(folder)
        except OSError as exc:
            onerror(exc)
            subfolders[:] = []
            continue
        if (st.st_dev, st.st_ino) in seen:
            subfolders[:] = []
            continue
        seen.add((st.st_dev, st.st_ino))
        subfolders.sort()
        found.extend(
            Path(folder) / f
            for f in files
            if f.startswith(SCENARIO_PREFIX) and f.endswith(".parquet")
        )
    return sorted(found), unreadable


def find_scenarios(root: Path | str) -> list[ScenarioFiles]:
    """All scenarios under a dataset root (``**/scenario_*.parquet``), sorted by path.

    Symlinked folders are followed (:func:`scenario_paths`).

    Args:
        root: a dataset root, one scenario folder, or one ``scenario_*.parquet`` file.

    Returns:
        The scenarios found (at least one).

    Raises:
        ScenarioError: the path does not exist, holds no scenario, or cannot be read (the
            message names the folder and why, not "no scenario").
    """
    r = Path(root)
    if r.is_file() and r.name.startswith(SCENARIO_PREFIX) and r.suffix == ".parquet":
        return [scenario_files(r)]
    if not r.exists():
        raise ScenarioError(f"{r}: no such file or directory")
    if not r.is_dir():
        raise ScenarioError(f"{r}: not a scenario_*.parquet file or a folder of scenarios")
    paths, unreadable = scenario_paths(r)
    found = [scenario_files(p) for p in paths]
    if not found and unreadable:
        raise ScenarioError(f"{unreadable[0]} (cannot read the folder; no AV2 scenario found)")
    if not found:
        raise ScenarioError(
            f"{r}: no AV2 scenarios found (expected {SCENARIO_GLOB} files, each with a "
            f"{MAP_PREFIX}*.json beside it)"
        )
    return found


def read_scenario_table(parquet_path: Path | str, columns: Sequence[str] | None = None) -> Any:
    """Read columns of an AV2 scenario table as a ``pyarrow.Table``.

    Args:
        parquet_path: the ``scenario_<id>.parquet`` file.
        columns: names to read (default: all).

    Returns:
        The table (one row per track and timestep).

    Raises:
        ScenarioError: missing or unreadable file, or a column missing (names file and field).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = Path(parquet_path)
    try:
        pf = pq.ParquetFile(p)
        check_parquet_budget(p, pf.metadata)
        if columns is not None:
            names = set(pf.schema_arrow.names)
            missing = [c for c in columns if c not in names]
            if missing:
                raise ScenarioError(f"{p}: missing column '{missing[0]}'")
        # ParquetFile.read skips the dataset layer of read_table: about 2x faster per file.
        return pf.read(columns=None if columns is None else list(columns), use_threads=False)
    except FileNotFoundError as exc:
        raise ScenarioError(f"{p}: scenario file not found") from exc
    except PermissionError as exc:
        raise ScenarioError(f"{p}: cannot read the scenario file: permission denied") from exc
    except (pa.ArrowException, OSError) as exc:
        raise ScenarioError(f"{p}: unreadable parquet file: {exc}") from exc


def table_scenario_ids(parquet_path: Path | str) -> frozenset[str]:
    """The scenario ids a scenario table holds in its own ``scenario_id`` column.

    They survive a copy under another file name, so provenance is checked on them (SPEC 9).

    Raises:
        ScenarioError: an unreadable table or no ``scenario_id`` column.
    """
    import pyarrow.compute as pc

    table = read_scenario_table(parquet_path, ["scenario_id"])
    values = pc.unique(table.column("scenario_id")).to_pylist()
    return frozenset(str(v) for v in values if v is not None)


def scenario_ids_of(parquet_path: Path | str, name_id: str) -> frozenset[str]:
    """``name_id`` and the ids the table holds (:func:`table_scenario_ids`).

    An unreadable table adds none: the scene is skipped as unreadable where it is loaded.
    """
    try:
        return frozenset({name_id}) | table_scenario_ids(parquet_path)
    except ScenarioError:
        return frozenset({name_id})


def check_parquet_budget(path: Path, metadata: Any) -> None:
    """Refuse a parquet file whose footer declares more rows or bytes than the budget.

    Args:
        path: the file (for the message).
        metadata: its ``pyarrow.parquet.FileMetaData`` (read from the footer, no data).

    Raises:
        ScenarioError: naming the file, the declared size and the limit.
    """
    problem = over_budget("parquet_rows", int(metadata.num_rows), "the table declares")
    if problem is None:
        size = sum(
            int(metadata.row_group(i).total_byte_size) for i in range(metadata.num_row_groups)
        )
        problem = over_budget("parquet_bytes", size, "the table's row groups hold (uncompressed)")
    if problem is not None:
        raise ScenarioError(f"{path}: {problem}")


def read_scenario_columns(
    parquet_path: Path | str, columns: Sequence[str] | None = None
) -> dict[str, npt.NDArray[Any]]:
    """Read columns of an AV2 scenario table into numpy arrays with pyarrow.

    Args:
        parquet_path: the ``scenario_<id>.parquet`` file.
        columns: names to read (default: all). Numeric columns come back as numpy arrays of
            their type, string columns as object arrays of ``str``.

    Returns:
        Column name -> (R,) array, R the number of rows (one per track and timestep).

    Raises:
        ScenarioError: missing or unreadable file, or a column missing (names file and field).
    """
    table = read_scenario_table(parquet_path, columns)
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def scenario_timestamps_ns(
    columns: dict[str, npt.NDArray[Any]], source: str = "<memory>"
) -> NDArrayFloat64:
    """(num_timestamps,) scenario timestamps, interpolated as av2's loader does.

    Args:
        columns: output of :func:`read_scenario_columns` with ``start_timestamp``,
            ``end_timestamp`` and ``num_timestamps``.
        source: file name for error messages.

    Returns:
        ``np.linspace(start, end, num)`` (float64 nanoseconds, like av2).
    """
    first = _first_values(columns, ("start_timestamp", "end_timestamp", "num_timestamps"), source)
    return np.linspace(first[0], first[1], num=int(first[2]))


def _first_values(
    columns: dict[str, npt.NDArray[Any]], names: Sequence[str], source: str
) -> list[Any]:
    out = []
    for name in names:
        col = columns.get(name)
        if col is None:
            raise ScenarioError(f"{source}: missing column '{name}'")
        if len(col) == 0:
            raise ScenarioError(f"{source}: the scenario table has no rows")
        out.append(col[0])
    return out


def focal_track_from_columns(
    columns: dict[str, npt.NDArray[Any]], source: str = "<memory>"
) -> FocalTrack:
    """The focal track of a scenario table already read into columns.

    Args:
        columns: at least :data:`FOCAL_COLUMNS` (from :func:`read_scenario_columns`).
        source: file name for error messages.

    Returns:
        The focal track, rows sorted by timestep.

    Raises:
        ScenarioError: a column is missing or the focal track has no rows.
    """
    focal_id, scenario_id, city = _first_values(
        columns, ("focal_track_id", "scenario_id", "city"), source
    )
    for name in FOCAL_COLUMNS:
        if name not in columns:
            raise ScenarioError(f"{source}: missing column '{name}'")
    rows = np.flatnonzero(columns["track_id"] == focal_id)
    if len(rows) == 0:
        raise NoFocalTrackError(f"{source}: focal_track_id {focal_id!r} has no rows in 'track_id'")
    ts = np.asarray(columns["timestep"][rows], dtype=np.int64)
    order = np.argsort(ts, kind="stable")
    rows, ts = rows[order], ts[order]
    types = columns["object_type"][rows]
    return FocalTrack(
        scenario_id=str(scenario_id),
        track_id=str(focal_id),
        object_type=str(types[0]),
        city_name=str(city),
        timesteps=ts,
        positions=np.stack(
            [columns["position_x"][rows], columns["position_y"][rows]], axis=1
        ).astype(np.float64, copy=False),
        headings=np.asarray(columns["heading"][rows], dtype=np.float64),
        velocities=np.stack(
            [columns["velocity_x"][rows], columns["velocity_y"][rows]], axis=1
        ).astype(np.float64, copy=False),
    )


def load_focal_track(files: ScenarioFiles | Path | str) -> FocalTrack:
    """Read a scenario's focal track, fast (pyarrow, only :data:`FOCAL_COLUMNS`).

    Args:
        files: the scenario, or its ``scenario_<id>.parquet`` path.

    Returns:
        The focal track (not yet filtered: see :func:`trajset_ros.argoverse.focal.check_focal`).

    Raises:
        ScenarioError: missing or corrupt file, missing column, no focal rows.
    """
    import pyarrow.compute as pc

    path = files.parquet_path if isinstance(files, ScenarioFiles) else Path(files)
    table = read_scenario_table(path, FOCAL_COLUMNS)
    if table.num_rows == 0:
        raise ScenarioError(f"{path}: the scenario table has no rows")
    # Select the focal rows in arrow, so only they are converted to numpy.
    focal_id = table.column("focal_track_id")[0].as_py()
    focal = table.filter(pc.equal(table.column("track_id"), focal_id))
    first = table.slice(0, 1)
    cols = {name: focal.column(name).to_numpy(zero_copy_only=False) for name in FOCAL_COLUMNS}
    for name in ("focal_track_id", "scenario_id", "city"):
        cols[name] = first.column(name).to_numpy(zero_copy_only=False)
    return focal_track_from_columns(cols, source=str(path))


def load_map(files: ScenarioFiles) -> VectorMap:
    """The scenario's vector map (:meth:`VectorMap.from_file`).

    Args:
        files: the scenario.

    Returns:
        The parsed map.

    Raises:
        ScenarioError: the map file is missing.
        MapFormatError: the map is unreadable or malformed (names file and field).
    """
    if not files.has_map:
        raise ScenarioError(
            f"{files.parquet_path}: no map file beside it (expected {files.map_path.name})"
        )
    return VectorMap.from_file(files.map_path)


def window_meta_path(files: ScenarioFiles) -> Path:
    """Where the sensor-log provenance sidecar of a scenario is (it may be absent)."""
    return files.parquet_path.parent / f"{WINDOW_META_PREFIX}{files.scenario_id}.json"


def source_log_id(files: ScenarioFiles) -> str | None:
    """The sensor log a scenario was converted from, or None (an AV2 forecasting scenario).

    Read from the ``window_meta_<id>.json`` sidecar that the sensor-log converter writes.

    Raises:
        ScenarioError: a sidecar that exists but cannot be read, naming the file and field.
    """
    path = window_meta_path(files)
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{path}: unreadable window sidecar: {exc}") from None
    log_id = doc.get("log_id") if isinstance(doc, dict) else None
    if not isinstance(log_id, str) or not log_id.strip():
        raise ScenarioError(f"{path}: field 'log_id': expected a non-empty string")
    return log_id
