"""Converting a sensor log into AV2 forecasting scenarios, written in the dataset's layout.

One folder per window (:mod:`trajset_ros.argoverse.sensor_windows`) with ``scenario_<id>.parquet``
(av2's schema: from numpy with :data:`~trajset_ros.argoverse.parquet.WRITER_ARROW`, or through av2's
own serializer; tests check both load identically with av2's loader) and
``log_map_archive_<id>.json`` (:mod:`trajset_ros.argoverse.forecasting_map`, whole or cropped), and
the ``window_meta_<id>.json`` sidecar naming the source log (train/test splits go by log).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from trajset_ros.argoverse.forecasting_map import ForecastingMap, forecasting_map_bytes
from trajset_ros.argoverse.parquet import WRITER_ARROW, WRITER_AV2, write_scenario_parquet
from trajset_ros.argoverse.scenarios import (
    MAP_PREFIX,
    SCENARIO_PREFIX,
    ScenarioFiles,
    window_meta_path,
)
from trajset_ros.argoverse.sensor_log import SensorLog, load_sensor_log
from trajset_ros.argoverse.sensor_windows import (
    Window,
    enumerate_windows,
    window_region,
    window_rows,
)
from trajset_ros.argoverse.window_split import (
    MOVING_DISPLACEMENT_M,
    PARTS,
    SPLIT_FILE,
    select_windows,
    split_tracks,
    track_strata,
)
from trajset_ros.core.atomic_io import atomic_write_bytes, write_json_atomic
from trajset_ros.core.errors import ArgumentError


def write_window(
    log: SensorLog,
    window: Window,
    out_root: Path,
    map_bytes: bytes | None = None,
    use_av2_serializer: bool = False,
    map_radius_m: float | None = None,
    forecasting_map: ForecastingMap | None = None,
) -> ScenarioFiles:
    """Write one window as ``out_root/<id>/scenario_<id>.parquet`` + ``log_map_archive_<id>.json``.

    Both files are written atomically (temp file and rename). The table is written from numpy
    columns (:data:`~trajset_ros.argoverse.parquet.WRITER_ARROW`, about 10x faster) or, with
    ``use_av2_serializer``, through av2's ``serialize_argoverse_scenario_parquet``.

    Args:
        log: the sensor log.
        window: the window.
        out_root: output dataset root.
        map_bytes: :func:`forecasting_map_bytes` (computed when None; pass it for many windows).
        use_av2_serializer: write through av2's serializer.
        map_radius_m: crop the map to this radius around the window's focal and AV paths
            (:meth:`ForecastingMap.crop_bytes`); None writes the full log map.
        forecasting_map: the indexed map for cropping (built when None).

    Returns:
        The files written.
    """
    sid = window.scenario_id(log.log_id)
    folder = Path(out_root) / sid
    folder.mkdir(parents=True, exist_ok=True)
    parquet = folder / f"{SCENARIO_PREFIX}{sid}.parquet"
    writer = WRITER_AV2 if use_av2_serializer else WRITER_ARROW
    write_scenario_parquet(parquet, window_rows(log, window), writer)
    map_path = folder / f"{MAP_PREFIX}{sid}.json"
    if map_radius_m is not None:
        fmap = forecasting_map if forecasting_map is not None else ForecastingMap.from_log(log)
        data = fmap.crop_bytes(window_region(log, window), map_radius_m)
    elif map_bytes is not None:
        data = map_bytes
    elif forecasting_map is not None:
        data = forecasting_map.to_bytes()
    else:
        data = forecasting_map_bytes(log)
    atomic_write_bytes(map_path, data)
    files = ScenarioFiles(scenario_id=sid, parquet_path=parquet, map_path=map_path)
    write_json_atomic(
        window_meta_path(files),
        {
            "log_id": log.log_id,
            "track_id": window.track_id,
            "start_frame": int(window.start_frame),
            "source": "trajset av2 from-sensor-log",
        },
    )
    return files


@dataclass(frozen=True)
class ConversionSummary:
    """What :func:`convert_sensor_log` did.

    Attributes:
        log_id: the log.
        num_frames: annotation sweeps in the log.
        num_tracks: annotated tracks.
        num_vehicle_tracks: vehicle tracks with at least one 110-frame window.
        num_windows: windows at the stride.
        num_written: scenarios written.
        stride: the stride.
        num_selected: windows whose focal track moves at least the minimum displacement.
        min_displacement_m: that minimum (0: every window).
        split: part -> windows written into ``out/<part>/`` (empty: no split).
    """

    log_id: str
    num_frames: int
    num_tracks: int
    num_vehicle_tracks: int
    num_windows: int
    num_written: int
    stride: int
    num_selected: int = 0
    min_displacement_m: float = 0.0
    split: dict[str, int] = field(default_factory=dict)


def iter_convert(
    log: SensorLog,
    out_root: Path,
    windows: Sequence[Window],
    map_radius_m: float | None = None,
) -> Iterator[ScenarioFiles]:
    """Write the given windows one by one (the map is parsed and indexed once).

    Args:
        log: the sensor log.
        out_root: output dataset root.
        windows: the windows to write.
        map_radius_m: crop each map to this radius (None: the full log map).

    Yields:
        The files of each scenario written.
    """
    fmap = ForecastingMap.from_log(log)
    full = fmap.to_bytes() if map_radius_m is None else None
    for w in windows:
        yield write_window(log, w, out_root, full, map_radius_m=map_radius_m, forecasting_map=fmap)


def convert_sensor_log(
    log_dir: Path | str,
    out_root: Path | str,
    stride: int = 1,
    limit: int | None = None,
    map_radius_m: float | None = None,
    min_displacement_m: float = 0.0,
    split_seed: int | None = None,
) -> ConversionSummary:
    """Convert a sensor log into forecasting scenarios (module docstring).

    Args:
        log_dir: the sensor log folder.
        out_root: output dataset root (created).
        stride: frames between window starts of one track.
        limit: write at most this many windows (the first ones in order); None for all.
        map_radius_m: crop each scenario's map to this radius around the window's focal and
            AV paths (None: the full log map).
        min_displacement_m: keep only windows whose focal track moves at least this far over
            the 6 s future (``trajset_ros.argoverse.window_split.focal_displacement``).
        split_seed: deal the tracks into a tuning and a reporting half with this seed
            (``split_tracks``) and write the windows into ``out/tuning/`` and
            ``out/reporting/``, with the split in ``out/split.json``; None: no split.

    Returns:
        Counts.

    Raises:
        SensorLogError: bad log files.
        MapFormatError: a malformed map.
        ValueError: a map radius or minimum displacement out of range.
    """
    if map_radius_m is not None and not map_radius_m > 0:
        raise ArgumentError("map_radius_m", f"must be > 0, got {map_radius_m}")
    if not min_displacement_m >= 0:
        raise ArgumentError("min_displacement_m", f"must be >= 0, got {min_displacement_m}")
    log = load_sensor_log(log_dir)
    windows = enumerate_windows(log, stride)
    selected = select_windows(log, windows, min_displacement_m)
    todo = selected if limit is None else selected[: max(limit, 0)]
    root = Path(out_root)
    parts: dict[str, int] = {}
    if split_seed is None:
        n = sum(1 for _ in iter_convert(log, root, todo, map_radius_m))
    else:
        strata = track_strata(log, todo)
        split = split_tracks((w.track_id for w in todo), split_seed, strata)
        n = 0
        for part in PARTS:
            mine = [w for w in todo if split.part_of(w.track_id) == part]
            parts[part] = sum(1 for _ in iter_convert(log, root / part, mine, map_radius_m))
            n += parts[part]
        write_json_atomic(
            root / SPLIT_FILE,
            {
                "log_id": log.log_id,
                "seed": split.seed,
                "by": "track_id",
                "stratified_by": "median focal displacement of the track's windows >= "
                f"{MOVING_DISPLACEMENT_M:g} m",
                "strata": {t: strata[t] for t in sorted(strata)},
                "stride": stride,
                "min_displacement_m": float(min_displacement_m),
                "tracks": {"tuning": list(split.tuning), "reporting": list(split.reporting)},
                "windows": parts,
            },
        )
    return ConversionSummary(
        log_id=log.log_id,
        num_frames=len(log.timestamps_ns),
        num_tracks=len(log.tracks),
        num_vehicle_tracks=len({w.track_id for w in windows}),
        num_windows=len(windows),
        num_written=n,
        stride=stride,
        num_selected=len(selected),
        min_displacement_m=float(min_displacement_m),
        split=parts,
    )
