"""Stage 1, ``scan``: find, check, classify and extract every scenario (Algorithm 1 lines 2-7).

:func:`scan_scene` is the builder's per-scene policy: which scenarios are kept, and why the
others are skipped. :func:`scan_chunk` runs it over one chunk of scenarios (a pool task);
:func:`run_scan` caches every finished chunk, so a killed scan resumes at the first missing
one, and then writes the scene index ``scenes.parquet`` (with the focal speed at t=49, which
the state clusters of ``trajset_ros.sets.clusters`` bin) and T_full per scene-type cluster
``tfull_<cluster>.npy`` (the focal futures in the actor frame, SPEC 2).
"""

from __future__ import annotations

import io
import math
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from trajset_ros.argoverse.focal import SKIP_BAD_SCENARIO
from trajset_ros.argoverse.scan import read_scenario
from trajset_ros.argoverse.scenarios import (
    ScenarioError,
    ScenarioFiles,
    find_scenarios,
    source_log_id,
)
from trajset_ros.build.cache import (
    CACHE_VERSION,
    bad_files,
    file_record,
    load_npz,
    read_checked_json,
    read_json,
    save_checked_npz,
    stage_dir,
    stage_key,
    write_checked_json,
)
from trajset_ros.build.config import BuildConfig, BuildError
from trajset_ros.build.progress import StageTimes, log, progress_bar
from trajset_ros.classify.lane_graph import get_lane_graph
from trajset_ros.classify.scene_type import classify_scene
from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.core.array_types import NDArrayFloat32, NDArrayFloat64, NDArrayInt
from trajset_ros.core.atomic_io import atomic_write_bytes, save_npy_atomic, write_json_atomic
from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTERS,
    NUM_FUTURE_STEPS,
    SCENE_TYPES,
)
from trajset_ros.core.process_pool import TaskRunner
from trajset_ros.core.turns import future_turns
from trajset_ros.sets.clusters import ClusterScheme

STATUS_KEPT: Final[str] = "kept"
SCAN_ERROR: Final[str] = "scan_error"
TAG_UNKNOWN: Final[int] = -1
SCAN_FIELDS: Final[tuple[str, ...]] = (
    "scenario_id",
    "status",
    "scene_type",
    "classifier_reason",
    "city",
    "map_id",
    "map_path",
    "parquet_path",
    "log_id",
    "error",
)
NO_LOG: Final[str] = ""  # log_id of a scene not converted from a sensor log
PAPER_SCHEME: Final[ClusterScheme] = ClusterScheme.paper()


@dataclass(frozen=True)
class ScannedScene:
    """What stage 1 keeps of one scenario.

    Attributes:
        status: :data:`STATUS_KEPT`, a skip reason (``trajset_ros.argoverse.focal.SKIP_REASONS``)
            or :data:`SCAN_ERROR` (an unexpected failure).
        error: the message behind a file-level skip or a scan error ("" otherwise).
        city: the scenario's city, once its focal track was read.
        map_id: the map's id, once the map was parsed.
        scene_type: Algorithm 1's scene type (kept scenes).
        classifier_reason: why the tag is unknown ("" otherwise).
        log_id: the sensor log a converted window came from ("" for AV2 scenarios).
        tag: 1, 0 or :data:`TAG_UNKNOWN`.
        pose: x, y, heading at t=49 in the map frame (kept scenes).
        speed: the focal track's speed at t=49, m/s (``speed_at_current``; NaN when skipped).
        future: (60, 2) float32 focal future in the actor frame (kept scenes).
    """

    status: str
    error: str = ""
    city: str = ""
    map_id: str = ""
    scene_type: str = ""
    classifier_reason: str = ""
    log_id: str = NO_LOG
    tag: int = TAG_UNKNOWN
    pose: tuple[float, float, float] | None = None
    speed: float = math.nan
    future: NDArrayFloat32 | None = None


def scan_scene(files: ScenarioFiles, settings: ClassifierSettings) -> ScannedScene:
    """The builder's per-scene policy: read, check, classify, extract (never raises).

    The skip policy is the AV2 layer's one (:func:`trajset_ros.argoverse.scan.read_scenario`: focal
    track read and checked before the map is parsed, so a skipped track costs no map parse); a
    kept scene is classified (Algorithm 1) and its future taken in the actor frame (lines 3-4).
    Anything unexpected is counted as ``scan_error`` with its message.

    Args:
        files: the scenario.
        settings: classifier settings.

    Returns:
        The scene; ``status`` says whether it is kept, or why not.
    """
    city = map_id = ""
    try:
        record = read_scenario(files)
        if record.focal is not None:
            city = str(record.focal.city_name)
        if record.skip_reason is not None:
            return ScannedScene(str(record.skip_reason), error=record.error or "", city=city)
        try:
            log_id = source_log_id(files) or NO_LOG
        except ScenarioError as exc:
            return ScannedScene(SKIP_BAD_SCENARIO, error=str(exc), city=city)
        track, vmap = record.focal, record.vector_map
        assert track is not None and vmap is not None  # a kept record has both
        map_id = vmap.map_id
        position = track.position_at_current
        heading = track.heading_at_current
        speed = track.speed_at_current
        result = classify_scene(get_lane_graph(vmap), position, heading, settings, speed=speed)
        return ScannedScene(
            STATUS_KEPT,
            city=city,
            map_id=map_id,
            scene_type=result.scene_type,
            classifier_reason=result.reason or "",
            log_id=log_id,
            tag=TAG_UNKNOWN if result.tag is None else int(result.tag),
            pose=(float(position[0]), float(position[1]), heading),
            speed=float(speed),
            future=track.future_local(),
        )
    except Exception as exc:  # one odd scene must not end a 200k-scene scan: count it
        return ScannedScene(
            SCAN_ERROR, error=f"{type(exc).__name__}: {exc}", city=city, map_id=map_id
        )


@dataclass(frozen=True)
class ScanTask:
    """One chunk of scenarios for a scan worker (picklable).

    Attributes:
        items: the chunk's scenarios.
        classifier: classifier settings.
    """

    items: tuple[ScenarioFiles, ...]
    classifier: ClassifierSettings


def scan_chunk(task: ScanTask) -> dict[str, Any]:
    """Scan one chunk with :func:`scan_scene` (stage 1 worker).

    Args:
        task: the chunk.

    Returns:
        Columns of the chunk: the string fields of :data:`SCAN_FIELDS` (n,), ``tag`` (n,) int8
        (-1 unknown or skipped), ``pose`` (n, 3) float64 (x, y, heading at t=49, NaN when
        skipped), ``speed`` (n,) float64 (speed at t=49, NaN when skipped), ``kept`` (n,) bool,
        and ``futures`` (n_kept, 60, 2) float32 in the actor frame.
    """
    n = len(task.items)
    cols: dict[str, list[str]] = {f: [] for f in SCAN_FIELDS}
    tags = np.full(n, TAG_UNKNOWN, dtype=np.int8)
    poses = np.full((n, 3), np.nan, dtype=np.float64)
    speeds = np.full(n, np.nan, dtype=np.float64)
    kept = np.zeros(n, dtype=bool)
    futures: list[NDArrayFloat32] = []
    for i, files in enumerate(task.items):
        scene = scan_scene(files, task.classifier)
        row = {
            "scenario_id": files.scenario_id,
            "status": scene.status,
            "scene_type": scene.scene_type,
            "classifier_reason": scene.classifier_reason,
            "city": scene.city,
            "map_id": scene.map_id,
            "map_path": str(files.map_path),
            "parquet_path": str(files.parquet_path),
            "log_id": scene.log_id,
            "error": scene.error,
        }
        for f in SCAN_FIELDS:
            cols[f].append(row[f])
        if scene.future is not None and scene.pose is not None:
            tags[i] = scene.tag
            poses[i] = scene.pose
            speeds[i] = scene.speed
            kept[i] = True
            futures.append(scene.future)
    out: dict[str, Any] = {f: np.array(cols[f], dtype=np.str_) for f in SCAN_FIELDS}
    out.update(
        tag=tags,
        pose=poses,
        speed=speeds,
        kept=kept,
        futures=(
            np.stack(futures).astype(np.float32)
            if futures
            else np.zeros((0, NUM_FUTURE_STEPS, 2), dtype=np.float32)
        ),
    )
    return out


def cluster_rows(scene_types: Any, cluster: str) -> NDArrayInt:
    """Row indices of a paper cluster's scenes among kept scenes of the given types (N,)."""
    return PAPER_SCHEME.rows_of(cluster, scene_types, ())


@dataclass(frozen=True)
class SceneIndex:
    """The scene index of stage 1 (kept scenes, in scenario-id order).

    Attributes:
        scenario_id: (N,) ids of the kept scenes.
        scene_type: (N,) ``intersection`` / ``non_intersection`` / ``unknown``.
        pose: (N, 3) x, y, heading at t=49 in the map frame.
        speed: (N,) focal speed at t=49, m/s.
        map_path: (N,) map file per scene.
        map_id: (N,) map id per scene.
        log_id: (N,) source sensor log per scene (None for AV2 scenarios).
        counts: found, kept, per scene type, skipped by reason.
        turns: (N,) each future's turn (``trajset_ros.classify.maneuvers.future_turns``, the
            ``maneuver`` scheme's pools), or None when not read.
    """

    scenario_id: list[str]
    scene_type: list[str]
    pose: NDArrayFloat64
    speed: NDArrayFloat64
    map_path: list[str]
    map_id: list[str]
    log_id: list[str | None]
    counts: dict[str, Any]
    turns: NDArrayInt | None = None

    def rows_of(self, cluster: str, scheme: ClusterScheme | None = None) -> NDArrayInt:
        """Row indices (into T_full) of a cluster's scenes (a speed cluster needs its scheme)."""
        if scheme is None:
            return cluster_rows(self.scene_type, cluster)
        return scheme.rows_of(cluster, self.scene_type, self.speed, self.turns)


def write_index(stage: Path, chunks: list[dict[str, Any]], found: int) -> list[str]:
    """Write ``scenes.parquet``, ``tfull_<cluster>.npy`` and ``counts.json`` from the chunks.

    Returns:
        The names of the files written (recorded with their checksums in ``done.json``).
    """
    cat = {f: np.concatenate([c[f] for c in chunks]) for f in (*SCAN_FIELDS, "tag", "kept")}
    pose = np.concatenate([c["pose"] for c in chunks])
    speed = np.concatenate([c["speed"] for c in chunks]).astype(np.float64)
    futures = np.concatenate([c["futures"] for c in chunks]).astype(np.float32)
    kept = cat["kept"].astype(bool)
    table = pa.table(
        {
            **{f: pa.array(cat[f].tolist(), pa.string()) for f in SCAN_FIELDS},
            "tag": pa.array(cat["tag"].astype(np.int8)),
            "kept": pa.array(kept),
            "x": pa.array(pose[:, 0]),
            "y": pa.array(pose[:, 1]),
            "heading": pa.array(pose[:, 2]),
            "speed": pa.array(speed),
        }
    )
    buf = io.BytesIO()
    pq.write_table(table, buf)
    atomic_write_bytes(stage / "scenes.parquet", buf.getvalue())
    types = cat["scene_type"][kept]
    for cluster in CLUSTERS:
        save_npy_atomic(stage / f"tfull_{cluster}.npy", futures[cluster_rows(types, cluster)])
    skipped: dict[str, int] = {}
    for s in cat["status"][~kept].tolist():
        skipped[s] = skipped.get(s, 0) + 1
    counts = {
        "found": int(found),
        "kept": int(kept.sum()),
        "skipped": int((~kept).sum()),
        "skipped_by_reason": dict(sorted(skipped.items())),
        "by_scene_type": {t: int((types == t).sum()) for t in SCENE_TYPES},
    }
    write_json_atomic(stage / "counts.json", counts)
    return ["scenes.parquet", *(f"tfull_{c}.npy" for c in CLUSTERS), "counts.json"]


def load_index(stage: Path) -> SceneIndex:
    """The scene index (kept scenes) of a finished scan folder.

    Raises:
        OSError, ValueError, KeyError, pyarrow.ArrowException: a damaged index.
    """
    table = pq.read_table(stage / "scenes.parquet")
    kept = np.asarray(table.column("kept").to_numpy(zero_copy_only=False), dtype=bool)
    col = {f: np.asarray(table.column(f).to_pylist(), dtype=object) for f in SCAN_FIELDS}
    pose = np.stack(
        [np.asarray(table.column(c).to_numpy(), dtype=np.float64) for c in ("x", "y", "heading")],
        axis=1,
    )
    return SceneIndex(
        scenario_id=[str(s) for s in col["scenario_id"][kept]],
        scene_type=[str(s) for s in col["scene_type"][kept]],
        pose=pose[kept],
        speed=np.asarray(table.column("speed").to_numpy(), dtype=np.float64)[kept],
        map_path=[str(s) for s in col["map_path"][kept]],
        map_id=[str(s) for s in col["map_id"][kept]],
        log_id=[str(s) if s else None for s in col["log_id"][kept]],
        counts=read_json(stage / "counts.json") or {},
        turns=future_turns(np.load(stage / f"tfull_{CLUSTER_ALL}.npy", mmap_mode="r")),
    )


def find_items(data_root: Path) -> list[ScenarioFiles]:
    """Every scenario under the data root, in scenario-id order.

    Raises:
        BuildError: the root cannot be searched, or holds no scenario.
    """
    try:
        found = find_scenarios(Path(data_root))
    except ScenarioError as exc:
        raise BuildError(str(exc)) from exc
    if not found:
        raise BuildError(f"{data_root}: no scenario_*.parquet files found")
    return sorted(found, key=lambda f: (f.scenario_id, str(f.parquet_path), str(f.map_path)))


def _file_stamps(items: list[ScenarioFiles]) -> list[tuple[int, int] | None]:
    stamps: list[tuple[int, int] | None] = []
    for f in items:
        for p in (f.parquet_path, f.map_path):
            try:
                st = os.stat(p)
            except OSError:
                stamps.append(None)
            else:
                stamps.append((st.st_size, st.st_mtime_ns))
    return stamps


def run_scan(
    cfg: BuildConfig, cache: Path, times: StageTimes, runner: TaskRunner
) -> tuple[SceneIndex, Path]:
    """Stage 1: scan, classify and extract every scenario (cached per chunk).

    Returns:
        The scene index and the stage's folder (whose name is its cache key).
    """
    items = find_items(cfg.data_root)
    names = [(f.scenario_id, str(f.parquet_path), str(f.map_path)) for f in items]
    classifier = cfg.classifier.to_dict()  # every field: a scan clusters as the node classifies
    key = stage_key("scan", CACHE_VERSION, names, _file_stamps(items), classifier, cfg.chunk_size)
    stage = stage_dir(cache, "scan", key)
    done = stage / "done.json"
    doc = read_checked_json(done)
    if isinstance(doc, dict):
        index = _verified_index(stage, doc)
        if index is not None:
            times.reused["scan"] = True
            log(f"stage scan: reusing the cached scan of {len(items)} scenarios")
            return index, stage
        done.unlink(missing_ok=True)
    times.reused["scan"] = False
    size = cfg.chunk_size
    chunks = [items[i : i + size] for i in range(0, len(items), size)]
    chunk_dir = stage / "chunks"
    chunk_dir.mkdir(parents=True, exist_ok=True)
    results: dict[int, dict[str, Any]] = {}
    todo: list[tuple[int, ScanTask]] = []
    for i, chunk in enumerate(chunks):
        cached = load_npz(chunk_dir / f"chunk_{i:06d}.npz")
        if cached is not None and _chunk_matches(cached, chunk):
            results[i] = cached
        else:
            todo.append((i, ScanTask(tuple(chunk), cfg.classifier)))
    done_scenes = sum(len(chunks[i]) for i in results)
    bar = progress_bar(len(items), "stage 1 scan", "scene", cfg.progress, done_scenes)
    t0 = time.perf_counter()
    for i, res in runner.run(scan_chunk, todo):
        save_checked_npz(chunk_dir / f"chunk_{i:06d}.npz", **res)
        results[i] = res
        bar.update(len(chunks[i]))
    bar.close()
    times.items["scan"] = sum(len(chunks[i]) for i, _ in todo)
    times.seconds["scan_compute"] = time.perf_counter() - t0
    written = write_index(stage, [results[i] for i in range(len(chunks))], len(items))
    record = file_record(stage, written)
    shutil.rmtree(chunk_dir, ignore_errors=True)
    write_checked_json(done, {"key": key, "scenarios": len(items), "files": record})
    return load_index(stage), stage


def _chunk_matches(cached: dict[str, Any], chunk: list[ScenarioFiles]) -> bool:
    ids = cached.get("scenario_id")
    return ids is not None and "speed" in cached and ids.tolist() == [f.scenario_id for f in chunk]


def _verified_index(stage: Path, done: dict[str, Any]) -> SceneIndex | None:
    """The cached index when every file matches the sizes and sha256 recorded, else None."""
    bad = bad_files(stage, done.get("files"))
    if bad:
        log(f"stage scan: cached {stage.name} damaged ({'; '.join(bad)}): scanning again")
        return None
    try:
        return load_index(stage)
    except (OSError, ValueError, KeyError, pa.ArrowException) as exc:
        log(f"stage scan: cached {stage / 'scenes.parquet'} unreadable ({exc}): scanning again")
        return None
