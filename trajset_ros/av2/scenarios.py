"""Finding and reading AV2 motion-forecasting scenarios (SPEC section 2), no ROS.

Two paths read a scenario's focal track:

- :func:`load_focal_track`, the bulk fast path of the builder: pyarrow reads only the columns
  it needs from ``scenario_<id>.parquet`` into numpy (about 1-2 ms a scenario);
- :func:`load_focal_track_av2`, the reference path through av2's own
  ``load_argoverse_scenario_parquet`` (about 20-40 ms: it builds an object per state).

Tests check that both give identical tracks. :func:`read_scenario_columns` is the shared
column reader (the bag converter reads every track with it). :func:`scan_scenarios` walks a
dataset, skipping and counting what cannot be used, and never stops at a bad file.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from trajset_ros.av2.focal import (
    SKIP_BAD_MAP,
    SKIP_BAD_SCENARIO,
    SKIP_MISSING_MAP,
    SKIP_NO_FOCAL,
    FocalTrack,
    SkipReason,
    check_focal,
)
from trajset_ros.av2.vector_map import MapFormatError, VectorMap
from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.errors import TrajsetError

SCENARIO_GLOB: Final[str] = "**/scenario_*.parquet"
SCAN_CHUNK: Final[int] = 256  # scenarios per task of a parallel scan
SCENARIO_PREFIX: Final[str] = "scenario_"
MAP_PREFIX: Final[str] = "log_map_archive_"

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
OPTIONAL_COLUMNS: Final[tuple[str, ...]] = ("map_id", "slice_id")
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


def find_scenarios(root: Path | str) -> list[ScenarioFiles]:
    """All scenarios under a dataset root (glob ``**/scenario_*.parquet``), sorted by path.

    Args:
        root: a dataset root, one scenario folder, or one ``scenario_*.parquet`` file.

    Returns:
        The scenarios found (at least one).

    Raises:
        ScenarioError: the path does not exist or holds no scenario.
    """
    r = Path(root)
    if r.is_file() and r.name.startswith(SCENARIO_PREFIX) and r.suffix == ".parquet":
        return [scenario_files(r)]
    if not r.exists():
        raise ScenarioError(f"{r}: no such file or directory")
    if not r.is_dir():
        raise ScenarioError(f"{r}: not a scenario_*.parquet file or a folder of scenarios")
    found = [scenario_files(p) for p in sorted(r.glob(SCENARIO_GLOB))]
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
        if columns is not None:
            names = set(pf.schema_arrow.names)
            missing = [c for c in columns if c not in names]
            if missing:
                raise ScenarioError(f"{p}: missing column '{missing[0]}'")
        # ParquetFile.read skips the dataset layer of read_table: about 2x faster per file.
        return pf.read(columns=None if columns is None else list(columns), use_threads=False)
    except FileNotFoundError as exc:
        raise ScenarioError(f"{p}: scenario file not found") from exc
    except (pa.ArrowException, OSError) as exc:
        raise ScenarioError(f"{p}: unreadable parquet file: {exc}") from exc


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
        The focal track (not yet filtered: see :func:`trajset_ros.av2.focal.check_focal`).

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


def load_focal_track_av2(files: ScenarioFiles | Path | str) -> FocalTrack:
    """Read a scenario's focal track through av2's ``load_argoverse_scenario_parquet``.

    The reference path for :func:`load_focal_track`.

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


@dataclass(frozen=True)
class ScenarioRecord:
    """One scenario of a dataset scan.

    Attributes:
        files: the scenario's files.
        focal: its focal track, when it could be read.
        vector_map: its map, when asked for and readable.
        skip_reason: None if the scenario is kept, else why not.
        error: the message of the error behind a file-level skip reason.
    """

    files: ScenarioFiles
    focal: FocalTrack | None
    vector_map: VectorMap | None
    skip_reason: SkipReason | None
    error: str | None = None

    @property
    def kept(self) -> bool:
        """Whether the scenario passes every check."""
        return self.skip_reason is None


def read_scenario(files: ScenarioFiles, load_vector_map: bool = True) -> ScenarioRecord:
    """Read and check one scenario without raising on bad input.

    Args:
        files: the scenario.
        load_vector_map: also parse (and so validate) its map.

    Returns:
        The record; on a bad file ``skip_reason`` says why and ``error`` holds the message.
    """
    try:
        focal = load_focal_track(files)
    except NoFocalTrackError as exc:
        return ScenarioRecord(files, None, None, SKIP_NO_FOCAL, str(exc))
    except ScenarioError as exc:
        return ScenarioRecord(files, None, None, SKIP_BAD_SCENARIO, str(exc))
    vmap: VectorMap | None = None
    if not files.has_map:
        msg = f"{files.parquet_path}: no map file beside it (expected {files.map_path.name})"
        return ScenarioRecord(files, focal, None, SKIP_MISSING_MAP, msg)
    if load_vector_map:
        try:
            vmap = VectorMap.from_file(files.map_path)
        except MapFormatError as exc:
            return ScenarioRecord(files, focal, None, SKIP_BAD_MAP, str(exc))
    return ScenarioRecord(files, focal, vmap, check_focal(focal))


def scan_scenarios(
    scenarios: Sequence[ScenarioFiles], load_vector_map: bool = True
) -> Iterator[ScenarioRecord]:
    """Read and check scenarios one by one; bad ones are yielded with a reason, never raised.

    Args:
        scenarios: from :func:`find_scenarios`.
        load_vector_map: also parse each map.

    Yields:
        One :class:`ScenarioRecord` per scenario, in order.
    """
    for files in scenarios:
        yield read_scenario(files, load_vector_map)


@dataclass
class ScanSummary:
    """Counts of a dataset scan (``trajset av2 info``).

    Attributes:
        num_scenarios: scenarios found.
        num_kept: scenarios that pass every check.
        focal_types: focal object type -> count (readable scenarios).
        skip_reasons: skip reason -> count.
        cities: city -> count (readable scenarios).
        examples: skip reason -> first error message seen.
    """

    num_scenarios: int = 0
    num_kept: int = 0
    focal_types: Counter[str] = field(default_factory=Counter)
    skip_reasons: Counter[str] = field(default_factory=Counter)
    cities: Counter[str] = field(default_factory=Counter)
    examples: dict[str, str] = field(default_factory=dict)

    def add(self, record: ScenarioRecord) -> None:
        """Count one scanned scenario."""
        self.num_scenarios += 1
        if record.focal is not None:
            self.focal_types[record.focal.object_type] += 1
            self.cities[record.focal.city_name] += 1
        if record.skip_reason is None:
            self.num_kept += 1
        else:
            self.skip_reasons[record.skip_reason] += 1
            if record.error is not None:
                self.examples.setdefault(record.skip_reason, record.error)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready counts."""
        return {
            "num_scenarios": self.num_scenarios,
            "num_kept": self.num_kept,
            "focal_types": dict(sorted(self.focal_types.items())),
            "skip_reasons": dict(sorted(self.skip_reasons.items())),
            "cities": dict(sorted(self.cities.items())),
            "examples": dict(sorted(self.examples.items())),
        }

    def merge(self, other: ScanSummary) -> None:
        """Add the counts of another summary (of other scenarios)."""
        self.num_scenarios += other.num_scenarios
        self.num_kept += other.num_kept
        self.focal_types.update(other.focal_types)
        self.skip_reasons.update(other.skip_reasons)
        self.cities.update(other.cities)
        for reason, msg in other.examples.items():
            self.examples.setdefault(reason, msg)


def _summarize_chunk(scenarios: Sequence[ScenarioFiles], load_vector_map: bool) -> ScanSummary:
    summary = ScanSummary()
    for record in scan_scenarios(scenarios, load_vector_map):
        summary.add(record)
    return summary


def summarize(
    root: Path | str,
    load_vector_map: bool = True,
    workers: int = 1,
    chunk_size: int = SCAN_CHUNK,
) -> ScanSummary:
    """Scan every scenario under ``root`` and count types and skip reasons.

    Args:
        root: dataset root (see :func:`find_scenarios`).
        load_vector_map: also parse each map (catches bad maps; slower).
        workers: processes to scan with (1 scans in this process).
        chunk_size: scenarios per task of a parallel scan.

    Returns:
        The counts (the same for any number of workers, examples aside).

    Raises:
        ScenarioError: the path holds no scenario.
        ValueError: workers < 1.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    found = find_scenarios(root)
    if workers == 1 or len(found) <= chunk_size:
        return _summarize_chunk(found, load_vector_map)
    from concurrent.futures import ProcessPoolExecutor

    chunks = [found[i : i + chunk_size] for i in range(0, len(found), max(chunk_size, 1))]
    summary = ScanSummary()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for part in pool.map(_summarize_chunk, chunks, [load_vector_map] * len(chunks)):
            summary.merge(part)
    return summary
