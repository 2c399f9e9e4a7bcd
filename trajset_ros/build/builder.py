"""The offline builder: AV2 scenes -> scene-specific anchor set artifacts (SPEC sections 4, 5, 8).

Four stages, each cached on disk under ``SETS_DIR/.trajset_build/`` and reused when its inputs
are unchanged:

1. ``scan``: find every scenario, load its focal track, classify the scene (Algorithm 1), and
   keep the focal future in the actor frame (Algorithm 1 line 4; SPEC 2) with the scene's id,
   tag, pose and map. Runs in parallel over chunks of scenarios; every finished chunk is cached,
   so a killed scan resumes at the first missing chunk. Output: the scene index
   (``scenes.parquet``) and T_full per cluster (``tfull_<cluster>.npy``).
2. ``sample``: one set per sampler, size, threshold and cluster (M_0 ``non_intersection``,
   M_1 ``intersection``, and ``all`` = T_full), cached per set as the chosen indices.
3. ``evaluate``: LB.minADE / LB.minFDE / miss rate of each set on its cluster's queries, and of
   each T_full set on each cluster's queries ("LB.minADE w/ T_full"); DAC on a seeded sample of
   each cluster's scenes (mean and standard error), cached per set and per chunk of scenes.
4. ``write``: one ``.npz`` artifact per set and ``manifest.json`` (:mod:`trajset_ros.sets.artifacts`),
   atomically; the manifest is written last, so a folder without it is never taken as a build.

Everything that decides a result (the scene order, the seeds, the DAC scene sample) is derived
from the configuration alone, never from timing or worker order, so a run killed at any point
and started again ends with artifacts byte-identical to those of an uninterrupted run.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Final, TypeVar

import numpy as np

from trajset_ros.core.errors import TrajsetError
from trajset_ros.core.atomic_io import (
    atomic_write_bytes,
    save_npy_atomic,
    save_npz_atomic,
    write_json_atomic,
)
from trajset_ros.core.pool import TaskRunner
from trajset_ros.sets.registry import (
    DEFAULT_SAMPLERS,
    SAMPLERS,
    SERVE_PREFERENCE,
    SET_SIZES,
    TAU_SAMPLERS,
)
from trajset_ros.core.array_types import NDArrayFloat32, NDArrayFloat64, NDArrayInt
from trajset_ros.sets.artifacts import (
    FORMAT_VERSION,
    MANIFEST_NAME,
    SET_SUFFIX,
    TrajectorySet,
    save_set,
    write_manifest,
)
from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_INTERSECTION,
    CLUSTER_NON_INTERSECTION,
    CLUSTERS,
    NUM_FUTURE_STEPS,
    SCENE_INTERSECTION,
    SCENE_NON_INTERSECTION,
    SCENE_UNKNOWN,
)

CACHE_DIR_NAME: Final[str] = ".trajset_build"
CACHE_VERSION: Final[int] = 2
DEFAULT_TAUS: Final[tuple[float, ...]] = (0.2, 0.5)
DEFAULT_DAC_SCENES: Final[int] = 200
DEFAULT_CHUNK_SIZE: Final[int] = 256
DAC_CHUNK_SIZE: Final[int] = 16
SERVE_POLICY: Final[str] = (
    "per cluster: the first of rids, random-threshold, random, metric, covernet that was built, "
    "at the first tau given and the largest size built; a cluster without sets and the unknown "
    "scene type are served the set of the same sampler and size sampled from T_full ('all')"
)
TAG_UNKNOWN: Final[int] = -1
STATUS_KEPT: Final[str] = "kept"


class BuildError(TrajsetError):
    """A build that cannot start or go on (bad output folder, no scenes, bad option)."""


@dataclass(frozen=True)
class BuildConfig:
    """Everything a build depends on.

    Attributes:
        data_root: AV2 motion-forecasting root (``**/scenario_*.parquet``).
        out: output folder for the set artifacts and manifest.
        sizes: set sizes k.
        samplers: sampler names (``trajset_ros.sets.samplers.SAMPLERS``).
        taus: thresholds (m) for ``random-threshold`` and ``rids``.
        seed: base seed; each set's seed is derived from it, the cluster and the size.
        workers: processes of the local pool (1 = run in this process).
        dac_scenes: scenes sampled per cluster for DAC.
        dac_resolution_m: drivable-area raster cell size.
        covernet_eps_m: epsilon of the CoverNet cover.
        chunk_size: scenarios per scan task.
        search_radius_m: classifier candidate radius (SPEC 3).
        heading_threshold_deg: classifier heading threshold (SPEC 3).
        max_goal_distance_m: classifier DFS bound (None = unbounded, the paper).
        dfs_roots: ``source`` or ``all_candidates``.
        scheduler: Dask distributed scheduler address (None = local pool).
        force: replace an output folder of another format version.
        progress: draw progress bars on stderr.
    """

    data_root: Path
    out: Path
    sizes: tuple[int, ...] = SET_SIZES
    samplers: tuple[str, ...] = DEFAULT_SAMPLERS
    taus: tuple[float, ...] = DEFAULT_TAUS
    seed: int = 0
    workers: int = 2
    dac_scenes: int = DEFAULT_DAC_SCENES
    dac_resolution_m: float = 0.1
    covernet_eps_m: float = 2.0
    chunk_size: int = DEFAULT_CHUNK_SIZE
    search_radius_m: float = 5.0
    heading_threshold_deg: float = 10.0
    max_goal_distance_m: float | None = None
    dfs_roots: str = "source"
    scheduler: str | None = None
    force: bool = False
    progress: bool = True

    def validate(self) -> None:
        """Check the options.

        Raises:
            BuildError: an option out of range or an unknown sampler.
        """
        if not self.sizes or any(int(k) < 1 for k in self.sizes):
            raise BuildError(f"--sizes: positive integers needed, got {list(self.sizes)}")
        bad = [s for s in self.samplers if s not in SAMPLERS]
        if bad or not self.samplers:
            raise BuildError(f"--samplers: unknown {bad}; choose from {list(SAMPLERS)}")
        if any(not (t > 0.0 and np.isfinite(t)) for t in self.taus):
            raise BuildError(f"--taus: positive thresholds needed, got {list(self.taus)}")
        if TAU_SAMPLERS & set(self.samplers) and not self.taus:
            raise BuildError("--taus: random-threshold and rids need at least one threshold")
        if self.workers < 1:
            raise BuildError(f"--workers: at least 1, got {self.workers}")
        if self.dac_scenes < 0:
            raise BuildError(f"--dac-scenes: 0 or more, got {self.dac_scenes}")
        if self.chunk_size < 1:
            raise BuildError(f"chunk_size: at least 1, got {self.chunk_size}")
        if not Path(self.data_root).is_dir():
            raise BuildError(f"{self.data_root}: data root is not a folder")
        from trajset_ros.classify.settings import ClassifierSettings

        try:
            ClassifierSettings(**self.classifier_params())
        except ValueError as exc:
            raise BuildError(f"classifier settings: {exc}") from exc

    def classifier_params(self) -> dict[str, Any]:
        """Keyword arguments of ``ClassifierSettings``."""
        return {
            "search_radius_m": float(self.search_radius_m),
            "heading_threshold_deg": float(self.heading_threshold_deg),
            "max_goal_distance_m": self.max_goal_distance_m,
            "dfs_roots": self.dfs_roots,
        }


@dataclass(frozen=True)
class SetSpec:
    """One set to build.

    Attributes:
        cluster: ``non_intersection``, ``intersection`` or ``all``.
        sampler: sampler name.
        size: requested size k.
        tau: threshold for ``random-threshold`` / ``rids`` (None otherwise).
    """

    cluster: str
    sampler: str
    size: int
    tau: float | None = None

    @property
    def name(self) -> str:
        """The artifact name, e.g. ``intersection-rids-tau0.2-k5000``."""
        tau = f"-tau{self.tau:g}" if self.tau is not None else ""
        return f"{self.cluster}-{self.sampler}{tau}-k{self.size}"


@dataclass
class StageTimes:
    """Wall time and work per stage of one run (for the summary and the benchmark)."""

    seconds: dict[str, float] = field(default_factory=dict)
    items: dict[str, int] = field(default_factory=dict)
    reused: dict[str, bool] = field(default_factory=dict)


@dataclass(frozen=True)
class BuildResult:
    """What a build produced.

    Attributes:
        manifest_path: the written ``manifest.json``.
        sets: set name -> set as written.
        serve: scene type -> served set name.
        counts: scene counts (found, kept, per scene type, skipped by reason).
        skipped_sets: set name -> why it was not built.
        times: per-stage wall times of this run.
    """

    manifest_path: Path
    sets: dict[str, TrajectorySet]
    serve: dict[str, str]
    counts: dict[str, Any]
    skipped_sets: dict[str, str]
    times: StageTimes


# --------------------------------------------------------------------------------------------
# Small helpers: hashing, seeds, atomic cache files.


def stable_hash(*parts: Any) -> str:
    """sha256 hex of a JSON rendering of ``parts`` (stable across processes and runs)."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()


def derive_seed(base_seed: int, *parts: Any) -> int:
    """A 32-bit seed from the base seed and a label (not Python's salted ``hash``)."""
    return int(stable_hash(int(base_seed), *parts)[:8], 16)


def set_seed(base_seed: int, cluster: str, size: int) -> int:
    """Seed of the sets of one cluster and size.

    ``random``, ``random-threshold`` and ``rids`` of the same cluster and size share it, so the
    thresholded set is the random set with its near-duplicates removed (the paper's Table 1
    pairs "Ran-Samp" with "Ran-Samp (0.2m)" this way) and RIDS refills that same set.
    """
    return derive_seed(base_seed, "set", cluster, int(size))


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _load_npz(path: Path) -> dict[str, Any] | None:
    """A cached npz as a dict, or None when missing or unreadable (then it is recomputed)."""
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
        return None


def _progress(total: int, desc: str, unit: str, enabled: bool) -> Any:
    from tqdm import tqdm

    tqdm.monitor_interval = 0  # no monitor thread (the pool forks)
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
        mininterval=0.5,
    )


def _log(msg: str) -> None:
    print(f"trajset build: {msg}", file=sys.stderr, flush=True)


# --------------------------------------------------------------------------------------------
# Executors: the core pool (local processes, or Dask with a scheduler address).

R = TypeVar("R")

# Modules the pool's fork server imports before it forks workers (see core.pool).
POOL_PRELOAD: Final[tuple[str, ...]] = (
    "pyarrow.parquet",
    "trajset_ros.build.builder",
    "trajset_ros.av2.scenarios",
    "trajset_ros.classify.scene_type",
    "trajset_ros.classify.lane_graph",
    "trajset_ros.sets.samplers",
    "trajset_ros.sets.metrics",
    "trajset_ros.dac.raster",
)


# --------------------------------------------------------------------------------------------
# Stage 1: scan, classify, extract.


@dataclass(frozen=True)
class ScanTask:
    """One chunk of scenarios for a scan worker (picklable).

    Attributes:
        items: (scenario_id, parquet path, map path or "") per scenario.
        classifier: keyword arguments of ``ClassifierSettings``.
    """

    items: tuple[tuple[str, str, str], ...]
    classifier: dict[str, Any]


SCAN_FIELDS: Final[tuple[str, ...]] = (
    "scenario_id",
    "status",
    "scene_type",
    "classifier_reason",
    "city",
    "map_id",
    "map_path",
    "parquet_path",
    "error",
)
SCAN_ERROR: Final[str] = "scan_error"


def scan_chunk(task: ScanTask) -> dict[str, Any]:
    """Scan one chunk: load, check, classify, extract (stage 1 worker; Algorithm 1 lines 2-7).

    A scenario that cannot be used is kept in the index with ``status`` = its skip reason
    (``trajset_ros.av2.focal.SKIP_REASONS``, or ``scan_error`` for an unexpected failure), the
    message in ``error``, and no future; its focal track is checked before its
    map is parsed, so a skipped scenario costs little.

    Args:
        task: the chunk.

    Returns:
        Columns of the chunk: the string fields of :data:`SCAN_FIELDS` (n,), ``tag`` (n,) int8
        (-1 unknown or skipped), ``pose`` (n, 3) float64 (x, y, heading at t=49, NaN when
        skipped), ``kept`` (n,) bool, and ``futures`` (n_kept, 60, 2) float32 in the actor frame.
    """
    from trajset_ros.av2.focal import (
        SKIP_BAD_MAP,
        SKIP_BAD_SCENARIO,
        SKIP_MISSING_MAP,
        SKIP_NO_FOCAL,
        SKIP_NON_FINITE,
        check_focal,
    )
    from trajset_ros.classify.lane_graph import get_lane_graph
    from trajset_ros.av2.scenarios import NoFocalTrackError, ScenarioError, load_focal_track
    from trajset_ros.classify.scene_type import classify_scene
    from trajset_ros.classify.settings import ClassifierSettings
    from trajset_ros.av2.vector_map import MapFormatError, VectorMap

    settings = ClassifierSettings(**task.classifier)
    n = len(task.items)
    cols: dict[str, list[str]] = {f: [] for f in SCAN_FIELDS}
    tags = np.full(n, TAG_UNKNOWN, dtype=np.int8)
    poses = np.full((n, 3), np.nan, dtype=np.float64)
    kept = np.zeros(n, dtype=bool)
    futures: list[NDArrayFloat32] = []
    for i, (sid, parquet, map_path) in enumerate(task.items):
        row = dict.fromkeys(SCAN_FIELDS, "")
        row.update(scenario_id=sid, parquet_path=parquet, map_path=map_path)
        status = STATUS_KEPT
        try:
            track = load_focal_track(parquet)
            row["city"] = str(track.city_name)
            reason = check_focal(track)
            if reason is not None:
                status = str(reason)
            elif not map_path or not os.path.isfile(map_path):
                status = SKIP_MISSING_MAP
            else:
                vmap = VectorMap.from_file(map_path)
                row["map_id"] = vmap.map_id
                position = np.asarray(track.position_at_current, dtype=np.float64)
                heading = float(track.heading_at_current)
                future = np.asarray(track.future_local(), dtype=np.float32)
                if future.shape != (NUM_FUTURE_STEPS, 2) or not np.isfinite(future).all():
                    status = SKIP_NON_FINITE
                else:
                    result = classify_scene(
                        get_lane_graph(vmap),
                        position,
                        heading,
                        settings,
                        speed=float(track.speed_at_current),
                    )
                    poses[i] = (position[0], position[1], heading)
                    row["scene_type"] = result.scene_type
                    row["classifier_reason"] = result.reason or ""
                    tags[i] = TAG_UNKNOWN if result.tag is None else int(result.tag)
                    futures.append(future)
                    kept[i] = True
        except NoFocalTrackError as exc:
            status, row["error"] = SKIP_NO_FOCAL, str(exc)
        except MapFormatError as exc:
            status, row["error"] = SKIP_BAD_MAP, str(exc)
        except (ScenarioError, OSError) as exc:
            status, row["error"] = SKIP_BAD_SCENARIO, str(exc)
        except Exception as exc:  # one odd scene must not end a 200k-scene scan: count it
            status, row["error"] = SCAN_ERROR, f"{type(exc).__name__}: {exc}"
        row["status"] = status
        for f in SCAN_FIELDS:
            cols[f].append(row[f])
    out: dict[str, Any] = {f: np.array(cols[f], dtype=np.str_) for f in SCAN_FIELDS}
    out.update(
        tag=tags,
        pose=poses,
        kept=kept,
        futures=(
            np.stack(futures).astype(np.float32)
            if futures
            else np.zeros((0, NUM_FUTURE_STEPS, 2), dtype=np.float32)
        ),
    )
    return out


@dataclass(frozen=True)
class SceneIndex:
    """The scene index of stage 1 (kept scenes, in scenario-id order).

    Attributes:
        scenario_id: (N,) ids of the kept scenes.
        scene_type: (N,) ``intersection`` / ``non_intersection`` / ``unknown``.
        pose: (N, 3) x, y, heading at t=49 in the map frame.
        map_path: (N,) map file per scene.
        map_id: (N,) map id per scene.
        counts: found, kept, per scene type, skipped by reason.
    """

    scenario_id: list[str]
    scene_type: list[str]
    pose: NDArrayFloat64
    map_path: list[str]
    map_id: list[str]
    counts: dict[str, Any]

    def rows_of(self, cluster: str) -> NDArrayInt:
        """Row indices (into T_full) of a cluster's scenes."""
        types = np.asarray(self.scene_type)
        if cluster == CLUSTER_ALL:
            return np.arange(len(types), dtype=np.int64)
        want = SCENE_INTERSECTION if cluster == CLUSTER_INTERSECTION else SCENE_NON_INTERSECTION
        return np.flatnonzero(types == want).astype(np.int64)


# --------------------------------------------------------------------------------------------
# Stage 2 / 3 workers (read the cached pools from disk, memoized per process).

_POOL_MEMO: dict[str, NDArrayFloat32] = {}


def _pool(path: str) -> NDArrayFloat32:
    arr = _POOL_MEMO.get(path)
    if arr is None:
        arr = np.load(path, mmap_mode="r", allow_pickle=False)
        _POOL_MEMO[path] = arr
    return arr


@dataclass(frozen=True)
class SampleTask:
    """One set to sample (picklable)."""

    spec: SetSpec
    pool_path: str
    seed: int
    params: dict[str, Any]


def sample_task(task: SampleTask) -> dict[str, Any]:
    """Sample one set (stage 2 worker).

    Returns:
        ``indices`` (K,) int64 into the cluster's T_full and ``info`` (the sampler's report),
        or ``error`` when the sampler refused (e.g. fewer candidates than k).
    """
    from trajset_ros.sets.registry import sample

    pool = np.asarray(_pool(task.pool_path))
    spec = task.spec
    if pool.shape[0] < spec.size:
        return {"error": f"the cluster has {pool.shape[0]} trajectories, fewer than k={spec.size}"}
    kwargs = dict(task.params)
    if spec.tau is not None:
        kwargs["tau"] = spec.tau
    try:
        res = sample(spec.sampler, pool, spec.size, task.seed, **kwargs)
    except ValueError as exc:
        return {"error": f"{spec.sampler}: {exc}"}
    info = {k: _jsonable(v) for k, v in dict(res.info).items()}
    return {"indices": np.asarray(res.indices, dtype=np.int64), "info": info}


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    return v


@dataclass(frozen=True)
class MetricTask:
    """Evaluate one set on one cluster's queries (picklable)."""

    set_pool_path: str
    indices_path: str
    query_pool_path: str


def metric_task(task: MetricTask) -> dict[str, float]:
    """LB.minADE, LB.minFDE and miss rate of a set on queries (SPEC 4; stage 3 worker)."""
    from trajset_ros.sets.metrics import set_metrics

    cached = _load_npz(Path(task.indices_path))
    if cached is None:
        raise BuildError(f"{task.indices_path}: cached set indices vanished")
    traj = np.asarray(_pool(task.set_pool_path)[np.sort(cached["indices"])])
    queries = np.asarray(_pool(task.query_pool_path))
    m = set_metrics(traj, queries)
    return {
        "lb_min_ade": float(m.lb_min_ade),
        "lb_min_fde": float(m.lb_min_fde),
        "miss_rate": float(m.miss_rate),
        "num_queries": int(queries.shape[0]),
    }


@dataclass(frozen=True)
class DacTask:
    """DAC of several sets on a chunk of scenes (picklable).

    Attributes:
        scenes: (map path, x, y, heading) per scene.
        sets: per scene, the names of the sets to evaluate there.
        set_sources: set name -> (pool path, indices path).
        resolution_m: raster cell size.
    """

    scenes: tuple[tuple[str, float, float, float], ...]
    sets: tuple[tuple[str, ...], ...]
    set_sources: dict[str, tuple[str, str]]
    resolution_m: float


def dac_task(task: DacTask) -> list[dict[str, float]]:
    """DAC per scene and set: place each set at the scene's focal pose (SPEC 4; stage 3 worker).

    The chunk's rasters are built once; the sets are then loaded one at a time (and dropped),
    so a worker holds one set, not every set of the build.

    Returns:
        Per scene, set name -> DAC (share of trajectories inside the drivable area).
    """
    from trajset_ros.dac.raster import DrivableAreaRaster, dac_mask_at_pose
    from trajset_ros.av2.vector_map import VectorMap

    rasters = [
        DrivableAreaRaster.from_map(VectorMap.from_file(map_path), task.resolution_m)
        for map_path, _, _, _ in task.scenes
    ]
    out: list[dict[str, float]] = [{} for _ in task.scenes]
    for name in dict.fromkeys(n for names in task.sets for n in names):
        pool_path, idx_path = task.set_sources[name]
        cached = _load_npz(Path(idx_path))
        if cached is None:
            raise BuildError(f"{idx_path}: cached set indices vanished")
        traj = np.ascontiguousarray(_pool(pool_path)[np.sort(cached["indices"])])
        for i, ((_, x, y, heading), names) in enumerate(zip(task.scenes, task.sets, strict=True)):
            if name not in names:
                continue
            # The set placed at the scene's focal pose (geometry.to_map_frame, fused).
            origin = np.array([x, y], dtype=np.float64)
            mask = np.asarray(dac_mask_at_pose(rasters[i], traj, origin, heading), dtype=bool)
            out[i][name] = float(mask.mean()) if mask.size else 0.0
    return [{n: res[n] for n in names} for res, names in zip(out, task.sets, strict=True)]


# --------------------------------------------------------------------------------------------
# The builder.


class Builder:
    """Runs the four stages of one build (see the module docstring).

    Args:
        config: the build configuration.
    """

    def __init__(self, config: BuildConfig) -> None:
        config.validate()
        self.cfg = replace(
            config, data_root=Path(config.data_root).absolute(), out=Path(config.out).absolute()
        )
        self.out = self.cfg.out
        self.cache = self.out / CACHE_DIR_NAME
        self.times = StageTimes()

    # ----- output folder checks -------------------------------------------------------------

    def check_output_folder(self) -> None:
        """Refuse a folder of another format version unless ``force`` (then clear it).

        Raises:
            BuildError: the folder holds a manifest or set artifact of another format version.
        """
        if not self.out.exists():
            return
        if not self.out.is_dir():
            raise BuildError(f"{self.out}: exists and is not a folder")
        problems = self._foreign_artifacts()
        if not problems:
            return
        if not self.cfg.force:
            raise BuildError(
                f"{self.out}: holds artifacts of another format version ({problems[0]}"
                f"{'' if len(problems) == 1 else f' and {len(problems) - 1} more'}); "
                "use --force to replace them"
            )
        _log(f"--force: removing {len(problems)} artifact(s) of another format version")
        (self.out / MANIFEST_NAME).unlink(missing_ok=True)
        for p in self.out.glob(f"*{SET_SUFFIX}"):
            p.unlink()
        shutil.rmtree(self.cache, ignore_errors=True)

    def _foreign_artifacts(self) -> list[str]:
        problems: list[str] = []
        manifest = self.out / MANIFEST_NAME
        if manifest.exists():
            doc = _read_json(manifest)
            version = doc.get("format_version") if isinstance(doc, dict) else None
            if version != FORMAT_VERSION:
                problems.append(f"{manifest.name}: format_version {version!r}")
        for p in sorted(self.out.glob(f"*{SET_SUFFIX}")):
            version = _npz_format_version(p)
            if version is _UNREADABLE:
                # Damaged (e.g. written by something killed midway): never served, since the
                # manifest's checksum fails; this build replaces or removes it.
                _log(f"{p.name}: unreadable set file, will be replaced")
            elif version != FORMAT_VERSION:
                problems.append(f"{p.name}: format_version {version!r}")
        return problems

    def _drop_stale_cache(self) -> None:
        """A cache written by another version of the builder is dropped (it is only a cache)."""
        marker = self.cache / "cache.json"
        if not marker.exists():
            return
        doc = _read_json(marker)
        version = doc.get("cache_version") if isinstance(doc, dict) else None
        if version != CACHE_VERSION:
            _log(f"{CACHE_DIR_NAME}: cache_version {version!r} is not {CACHE_VERSION}: dropped")
            shutil.rmtree(self.cache, ignore_errors=True)

    # ----- run ------------------------------------------------------------------------------

    def run(self) -> BuildResult:
        """Run (or resume) every stage and write the artifacts.

        Returns:
            What was written.
        """
        self.check_output_folder()
        self._drop_stale_cache()
        self.cache.mkdir(parents=True, exist_ok=True)
        write_json_atomic(
            self.cache / "cache.json",
            {"cache_version": CACHE_VERSION, "format_version": FORMAT_VERSION},
        )
        with TaskRunner(self.cfg.workers, self.cfg.scheduler, POOL_PRELOAD) as runner:
            index, scan_key = self._timed("scan", lambda: self.stage_scan(runner))
            pools = {c: self.cache / "scan" / scan_key / f"tfull_{c}.npy" for c in CLUSTERS}
            sampled, skipped, sample_dir = self._timed(
                "sample", lambda: self.stage_sample(runner, index, pools, scan_key)
            )
            metrics = self._timed(
                "evaluate", lambda: self.stage_evaluate(runner, index, pools, sampled, sample_dir)
            )
        result = self._timed(
            "write", lambda: self.stage_write(index, pools, sampled, skipped, metrics, sample_dir)
        )
        write_json_atomic(self.cache / "timings.json", asdict(self.times))
        return result

    def _timed(self, stage: str, fn: Callable[[], R]) -> R:
        t0 = time.perf_counter()
        _log(f"stage {stage}: start")
        out = fn()
        self.times.seconds[stage] = time.perf_counter() - t0
        _log(f"stage {stage}: done in {self.times.seconds[stage]:.2f} s")
        return out

    # ----- stage 1 --------------------------------------------------------------------------

    def _find(self) -> list[tuple[str, str, str]]:
        from trajset_ros.av2.scenarios import ScenarioError, find_scenarios

        try:
            found = find_scenarios(Path(self.cfg.data_root))
        except ScenarioError as exc:
            raise BuildError(str(exc)) from exc
        items = [(str(f.scenario_id), str(f.parquet_path), str(f.map_path)) for f in found]
        items.sort()
        return items

    def stage_scan(self, runner: TaskRunner) -> tuple[SceneIndex, str]:
        """Stage 1: scan, classify and extract every scenario (cached per chunk).

        Returns:
            The scene index and the stage's cache key.
        """
        items = self._find()
        if not items:
            raise BuildError(f"{self.cfg.data_root}: no scenario_*.parquet files found")
        stamps = []
        for _, parquet, map_path in items:
            for p in (parquet, map_path):
                try:
                    st = os.stat(p) if p else None
                except OSError:
                    st = None
                stamps.append((st.st_size, st.st_mtime_ns) if st else None)
        key = stable_hash(
            "scan", CACHE_VERSION, items, stamps, self.cfg.classifier_params(), self.cfg.chunk_size
        )[:20]
        stage_dir = self.cache / "scan" / key
        _prune_siblings(stage_dir)
        done = stage_dir / "done.json"
        if _read_json(done) is not None:
            self.times.reused["scan"] = True
            _log(f"stage scan: reusing the cached scan of {len(items)} scenarios")
            return self._load_index(stage_dir), key
        self.times.reused["scan"] = False
        chunks = [
            items[i : i + self.cfg.chunk_size] for i in range(0, len(items), self.cfg.chunk_size)
        ]
        chunk_dir = stage_dir / "chunks"
        chunk_dir.mkdir(parents=True, exist_ok=True)
        results: dict[int, dict[str, Any]] = {}
        todo: list[tuple[int, ScanTask]] = []
        for i, chunk in enumerate(chunks):
            cached = _load_npz(chunk_dir / f"chunk_{i:06d}.npz")
            if cached is not None and len(cached["scenario_id"]) == len(chunk):
                results[i] = cached
            else:
                todo.append((i, ScanTask(tuple(chunk), self.cfg.classifier_params())))
        bar = _progress(len(items), "stage 1 scan", "scene", self.cfg.progress)
        bar.update(sum(len(chunks[i]) for i in results))
        t0 = time.perf_counter()
        for i, res in runner.run(scan_chunk, todo):
            save_npz_atomic(chunk_dir / f"chunk_{i:06d}.npz", **res)
            results[i] = res
            bar.update(len(chunks[i]))
        bar.close()
        self.times.items["scan"] = sum(len(chunks[i]) for i, _ in todo)
        self.times.seconds["scan_compute"] = time.perf_counter() - t0
        ordered = [results[i] for i in range(len(chunks))]
        self._write_index(stage_dir, ordered, len(items))
        shutil.rmtree(chunk_dir, ignore_errors=True)
        write_json_atomic(done, {"key": key, "scenarios": len(items)})
        return self._load_index(stage_dir), key

    def _write_index(self, stage_dir: Path, chunks: list[dict[str, Any]], found: int) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        cat = {f: np.concatenate([c[f] for c in chunks]) for f in (*SCAN_FIELDS, "tag", "kept")}
        pose = np.concatenate([c["pose"] for c in chunks])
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
            }
        )
        import io

        buf = io.BytesIO()
        pq.write_table(table, buf)
        atomic_write_bytes(stage_dir / "scenes.parquet", buf.getvalue())
        types = cat["scene_type"][kept]
        for cluster in CLUSTERS:
            if cluster == CLUSTER_ALL:
                sel = np.ones(len(types), dtype=bool)
            else:
                want = (
                    SCENE_INTERSECTION
                    if cluster == CLUSTER_INTERSECTION
                    else SCENE_NON_INTERSECTION
                )
                sel = types == want
            save_npy_atomic(stage_dir / f"tfull_{cluster}.npy", futures[sel])
        statuses = cat["status"]
        skipped: dict[str, int] = {}
        for s in statuses[~kept].tolist():
            skipped[s] = skipped.get(s, 0) + 1
        counts = {
            "found": int(found),
            "kept": int(kept.sum()),
            "skipped": int((~kept).sum()),
            "skipped_by_reason": dict(sorted(skipped.items())),
            "by_scene_type": {
                t: int((types == t).sum())
                for t in (SCENE_NON_INTERSECTION, SCENE_INTERSECTION, SCENE_UNKNOWN)
            },
        }
        write_json_atomic(stage_dir / "counts.json", counts)

    def _load_index(self, stage_dir: Path) -> SceneIndex:
        import pyarrow.parquet as pq

        table = pq.read_table(stage_dir / "scenes.parquet")
        kept = np.asarray(table.column("kept").to_numpy(zero_copy_only=False), dtype=bool)
        col = {f: np.asarray(table.column(f).to_pylist(), dtype=object) for f in SCAN_FIELDS}
        pose = np.stack(
            [
                np.asarray(table.column(c).to_numpy(), dtype=np.float64)
                for c in ("x", "y", "heading")
            ],
            axis=1,
        )
        counts = _read_json(stage_dir / "counts.json") or {}
        return SceneIndex(
            scenario_id=[str(s) for s in col["scenario_id"][kept]],
            scene_type=[str(s) for s in col["scene_type"][kept]],
            pose=pose[kept],
            map_path=[str(s) for s in col["map_path"][kept]],
            map_id=[str(s) for s in col["map_id"][kept]],
            counts=counts,
        )

    # ----- stage 2 --------------------------------------------------------------------------

    def specs(self) -> list[SetSpec]:
        """Every set of the build, in a fixed order."""
        out: list[SetSpec] = []
        for cluster in CLUSTERS:
            for sampler in self.cfg.samplers:
                for size in sorted({int(k) for k in self.cfg.sizes}):
                    if sampler in TAU_SAMPLERS:
                        out.extend(SetSpec(cluster, sampler, size, float(t)) for t in self.cfg.taus)
                    else:
                        out.append(SetSpec(cluster, sampler, size))
        return out

    def sampler_params(self, spec: SetSpec) -> dict[str, Any]:
        """Extra keyword arguments of ``samplers.sample`` for a spec."""
        if spec.sampler == "covernet":
            return {"eps": float(self.cfg.covernet_eps_m)}
        return {}

    def stage_sample(
        self,
        runner: TaskRunner,
        index: SceneIndex,
        pools: Mapping[str, Path],
        scan_key: str,
    ) -> tuple[dict[str, SetSpec], dict[str, str], Path]:
        """Stage 2: sample every set (cached per set).

        Returns:
            Built set name -> spec, skipped set name -> reason, and the stage's folder.
        """
        specs = self.specs()
        key = stable_hash("sample", scan_key, self.cfg.seed, self.cfg.covernet_eps_m)[:20]
        stage_dir = self.cache / "sample" / key
        _prune_siblings(stage_dir)
        stage_dir.mkdir(parents=True, exist_ok=True)
        sampled: dict[str, SetSpec] = {}
        skipped: dict[str, str] = {}
        todo: list[tuple[int, SampleTask]] = []
        for i, spec in enumerate(specs):
            path = stage_dir / f"{spec.name}.npz"
            cached = _load_npz(path)
            if cached is not None:
                if "error" in cached:
                    skipped[spec.name] = str(cached["error"])
                else:
                    sampled[spec.name] = spec
                continue
            todo.append(
                (
                    i,
                    SampleTask(
                        spec,
                        str(pools[spec.cluster]),
                        set_seed(self.cfg.seed, spec.cluster, spec.size),
                        self.sampler_params(spec),
                    ),
                )
            )
        self.times.reused["sample"] = not todo
        bar = _progress(len(specs), "stage 2 sample", "set", self.cfg.progress)
        bar.update(len(specs) - len(todo))
        for i, res in runner.run(sample_task, todo):
            spec = specs[i]
            path = stage_dir / f"{spec.name}.npz"
            if "error" in res:
                save_npz_atomic(path, error=np.array(res["error"]))
                skipped[spec.name] = res["error"]
            else:
                save_npz_atomic(
                    path,
                    indices=res["indices"],
                    info=np.array(json.dumps(res["info"], sort_keys=True)),
                )
                sampled[spec.name] = spec
            bar.update(1)
        bar.close()
        self.times.items["sample"] = len(todo)
        order = {s.name: i for i, s in enumerate(specs)}
        sampled = dict(sorted(sampled.items(), key=lambda kv: order[kv[0]]))
        return sampled, dict(sorted(skipped.items())), stage_dir

    # ----- stage 3 --------------------------------------------------------------------------

    def dac_sample(self, index: SceneIndex, cluster: str) -> NDArrayInt:
        """The seeded sample of a cluster's scenes used for DAC (row indices, sorted)."""
        rows = index.rows_of(cluster)
        n = min(self.cfg.dac_scenes, len(rows))
        rng = np.random.default_rng(derive_seed(self.cfg.seed, "dac", cluster))
        return np.sort(rng.choice(rows, size=n, replace=False)) if n else rows[:0]

    def stage_evaluate(
        self,
        runner: TaskRunner,
        index: SceneIndex,
        pools: Mapping[str, Path],
        sampled: Mapping[str, SetSpec],
        sample_dir: Path,
    ) -> dict[str, dict[str, Any]]:
        """Stage 3: displacement metrics and DAC of every set (cached per set / scene chunk).

        Returns:
            Set name -> ``{"queries": {cluster: metrics}, "dac": {cluster: {mean, se, ...}}}``.
        """
        key = stable_hash(
            "evaluate", sample_dir.name, self.cfg.dac_scenes, self.cfg.dac_resolution_m
        )[:20]
        stage_dir = self.cache / "evaluate" / key
        _prune_siblings(stage_dir)
        (stage_dir / "lb").mkdir(parents=True, exist_ok=True)
        (stage_dir / "dac").mkdir(parents=True, exist_ok=True)
        sizes = {c: int(np.load(pools[c], mmap_mode="r").shape[0]) for c in CLUSTERS}

        # Displacement metrics: each set on its own cluster's queries; T_full sets on all.
        jobs: list[tuple[str, str]] = []
        for name, spec in sampled.items():
            query_clusters = CLUSTERS if spec.cluster == CLUSTER_ALL else (spec.cluster,)
            jobs.extend((name, q) for q in query_clusters if sizes[q] > 0)
        lb: dict[tuple[str, str], dict[str, float]] = {}
        todo: list[tuple[int, MetricTask]] = []
        for i, (name, q) in enumerate(jobs):
            doc = _read_json(stage_dir / "lb" / f"{name}@{q}.json")
            if isinstance(doc, dict):
                lb[(name, q)] = doc
            else:
                spec = sampled[name]
                todo.append(
                    (
                        i,
                        MetricTask(
                            str(pools[spec.cluster]),
                            str(sample_dir / f"{name}.npz"),
                            str(pools[q]),
                        ),
                    )
                )
        # Long tasks first so the pool drains evenly.
        todo.sort(key=lambda t: -sampled[jobs[t[0]][0]].size * sizes[jobs[t[0]][1]])
        bar = _progress(len(jobs), "stage 3 LB metrics", "eval", self.cfg.progress)
        bar.update(len(jobs) - len(todo))
        for i, res in runner.run(metric_task, todo):
            name, q = jobs[i]
            write_json_atomic(stage_dir / "lb" / f"{name}@{q}.json", res)
            lb[(name, q)] = res
            bar.update(1)
        bar.close()
        self.times.items["evaluate_lb"] = len(todo)

        # DAC: every set of cluster c on c's scene sample; T_full sets on every sample.
        samples = {c: self.dac_sample(index, c) for c in CLUSTERS}
        scene_rows = sorted({int(r) for c in CLUSTERS for r in samples[c]})
        per_scene_sets: dict[int, list[str]] = {r: [] for r in scene_rows}
        for c in CLUSTERS:
            for r in samples[c].tolist():
                for name, spec in sampled.items():
                    if (spec.cluster in (c, CLUSTER_ALL)) and name not in per_scene_sets[r]:
                        per_scene_sets[r].append(name)
        sources = {
            name: (str(pools[spec.cluster]), str(sample_dir / f"{name}.npz"))
            for name, spec in sampled.items()
        }
        chunks = [
            scene_rows[i : i + DAC_CHUNK_SIZE] for i in range(0, len(scene_rows), DAC_CHUNK_SIZE)
        ]
        per_scene: dict[int, dict[str, float]] = {}
        dac_todo: list[tuple[int, DacTask]] = []
        for ci, rows in enumerate(chunks):
            path = stage_dir / "dac" / f"chunk_{ci:06d}.json"
            doc = _read_json(path)
            if (
                isinstance(doc, dict)
                and doc.get("rows") == rows
                # the same sets per scene (a build with other sizes or samplers has others)
                and [sorted(d) for d in doc.get("dac", [])]
                == [sorted(per_scene_sets[r]) for r in rows]
            ):
                for r, res in zip(rows, doc["dac"], strict=True):
                    per_scene[r] = res
                continue
            dac_todo.append(
                (
                    ci,
                    DacTask(
                        scenes=tuple(
                            (
                                index.map_path[r],
                                float(index.pose[r, 0]),
                                float(index.pose[r, 1]),
                                float(index.pose[r, 2]),
                            )
                            for r in rows
                        ),
                        sets=tuple(tuple(per_scene_sets[r]) for r in rows),
                        set_sources={n: sources[n] for r in rows for n in per_scene_sets[r]},
                        resolution_m=self.cfg.dac_resolution_m,
                    ),
                )
            )
        bar = _progress(len(scene_rows), "stage 3 DAC", "scene", self.cfg.progress)
        bar.update(len(scene_rows) - sum(len(chunks[ci]) for ci, _ in dac_todo))
        for ci, dac_res in runner.run(dac_task, dac_todo):
            rows = chunks[ci]
            write_json_atomic(
                stage_dir / "dac" / f"chunk_{ci:06d}.json", {"rows": rows, "dac": dac_res}
            )
            for r, d in zip(rows, dac_res, strict=True):
                per_scene[r] = d
            bar.update(len(rows))
        bar.close()
        self.times.items["evaluate_dac_scenes"] = sum(len(chunks[ci]) for ci, _ in dac_todo)
        self.times.reused["evaluate"] = not todo and not dac_todo

        out: dict[str, dict[str, Any]] = {}
        for name, spec in sampled.items():
            queries = {q: lb[(name, q)] for (n, q) in jobs if n == name}
            dac: dict[str, Any] = {}
            for c in CLUSTERS:
                if spec.cluster not in (c, CLUSTER_ALL) or len(samples[c]) == 0:
                    continue
                vals = np.array([per_scene[int(r)][name] for r in samples[c]], dtype=np.float64)
                dac[c] = dac_summary(vals)
            out[name] = {"queries": queries, "dac": dac}
        return out

    # ----- stage 4 --------------------------------------------------------------------------

    def choose_served(self, sampled: Mapping[str, SetSpec]) -> dict[str, str]:
        """The set served per scene type (see :data:`SERVE_POLICY`)."""
        by_cluster: dict[str, list[SetSpec]] = {c: [] for c in CLUSTERS}
        for spec in sampled.values():
            by_cluster[spec.cluster].append(spec)

        def pick(specs: list[SetSpec]) -> SetSpec | None:
            for sampler in SERVE_PREFERENCE:
                cands = [s for s in specs if s.sampler == sampler]
                if sampler in TAU_SAMPLERS:
                    cands = [s for s in cands if s.tau == float(self.cfg.taus[0])]
                if cands:
                    return max(cands, key=lambda s: s.size)
            return None

        chosen_all = pick(by_cluster[CLUSTER_ALL])
        if chosen_all is None:
            raise BuildError("no set could be sampled from T_full (all sizes larger than T_full?)")
        serve: dict[str, str] = {SCENE_UNKNOWN: chosen_all.name}
        for cluster, scene_type in (
            (CLUSTER_NON_INTERSECTION, SCENE_NON_INTERSECTION),
            (CLUSTER_INTERSECTION, SCENE_INTERSECTION),
        ):
            chosen = pick(by_cluster[cluster])
            serve[scene_type] = chosen.name if chosen is not None else chosen_all.name
        return serve

    def stage_write(
        self,
        index: SceneIndex,
        pools: Mapping[str, Path],
        sampled: Mapping[str, SetSpec],
        skipped: Mapping[str, str],
        metrics: Mapping[str, dict[str, Any]],
        sample_dir: Path,
    ) -> BuildResult:
        """Stage 4: write the set artifacts and, last, the manifest (all atomic)."""
        serve = self.choose_served(sampled)
        manifest = self.out / MANIFEST_NAME
        # A folder being rewritten has no manifest, so it is never taken for a finished build.
        manifest.unlink(missing_ok=True)
        counts = dict(index.counts)
        counts["clusters"] = {c: len(index.rows_of(c)) for c in CLUSTERS}
        source = {
            "dataset": "Argoverse 2 motion forecasting layout",
            "data_root": str(self.cfg.data_root),
            "scene_counts": counts,
        }
        written: dict[str, TrajectorySet] = {}
        bar = _progress(len(sampled), "stage 4 write", "set", self.cfg.progress)
        for name, spec in sampled.items():
            cached = _load_npz(sample_dir / f"{name}.npz")
            if cached is None:
                raise BuildError(f"{sample_dir / name}.npz: cached set vanished")
            indices = np.sort(np.asarray(cached["indices"], dtype=np.int64))
            traj = np.asarray(np.load(pools[spec.cluster], mmap_mode="r")[indices])
            info = _deterministic(json.loads(str(cached["info"])))
            params: dict[str, Any] = {"requested_size": spec.size, **self.sampler_params(spec)}
            if spec.tau is not None:
                params["tau"] = spec.tau
            meta = {
                "name": name,
                "cluster": spec.cluster,
                "sampler": spec.sampler,
                "params": params,
                "sampler_info": info,
                "seed": set_seed(self.cfg.seed, spec.cluster, spec.size),
                "base_seed": int(self.cfg.seed),
                "source": source,
                "source_indices_sha256": hashlib.sha256(indices.tobytes()).hexdigest(),
                "metrics": metrics[name],
            }
            written[name] = save_set(self.out / f"{name}{SET_SUFFIX}", traj, meta)
            bar.update(1)
        bar.close()
        info_doc = {
            "dataset": source,
            "build": {
                "sizes": sorted({int(k) for k in self.cfg.sizes}),
                "samplers": list(self.cfg.samplers),
                "taus": [float(t) for t in self.cfg.taus],
                "seed": int(self.cfg.seed),
                "dac_scenes": int(self.cfg.dac_scenes),
                "dac_resolution_m": float(self.cfg.dac_resolution_m),
                "covernet_eps_m": float(self.cfg.covernet_eps_m),
                "classifier": self.cfg.classifier_params(),
            },
            "serve_policy": SERVE_POLICY,
            "skipped_sets": dict(skipped),
        }
        path = write_manifest(self.out, written, serve, info_doc)
        listed = {f"{n}{SET_SUFFIX}" for n in written}
        for p in self.out.glob(f"*{SET_SUFFIX}"):
            if p.name not in listed:
                p.unlink()
        self.times.items["write"] = len(written)
        return BuildResult(path, written, serve, counts, dict(skipped), self.times)


def _deterministic(info: dict[str, Any]) -> dict[str, Any]:
    """A sampler's info without wall times (artifacts must not depend on timing)."""
    return {
        k: v
        for k, v in info.items()
        if not (k == "seconds" or k.endswith("_seconds") or k in ("elapsed", "time"))
    }


def dac_summary(values: NDArrayFloat64) -> dict[str, float]:
    """Mean, standard error and count of per-scene DAC values.

    Args:
        values: (S,) DAC per scene.

    Returns:
        ``mean``, ``se`` (sample std / sqrt(S); 0 for one scene), ``n_scenes``.
    """
    n = int(values.size)
    mean = float(values.mean()) if n else float("nan")
    se = float(values.std(ddof=1) / np.sqrt(n)) if n > 1 else 0.0
    return {"mean": mean, "se": se, "n_scenes": n}


_UNREADABLE: Final[object] = object()


def _npz_format_version(path: Path) -> Any:
    """The ``format_version`` in a set file's metadata (None if absent), or ``_UNREADABLE``."""
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as npz:
            meta = json.loads(str(npz["metadata"]))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return _UNREADABLE
    return meta.get("format_version") if isinstance(meta, dict) else None


def _prune_siblings(stage_dir: Path) -> None:
    """Remove cached results of other keys beside ``stage_dir`` (an older configuration)."""
    parent = stage_dir.parent
    if not parent.is_dir():
        return
    for p in parent.iterdir():
        if p.is_dir() and p.name != stage_dir.name:
            shutil.rmtree(p, ignore_errors=True)


def build(config: BuildConfig) -> BuildResult:
    """Run (or resume) a build.

    Args:
        config: the configuration.

    Returns:
        What was written.
    """
    return Builder(config).run()


def format_summary(result: BuildResult) -> str:
    """A short human summary: scenes, skipped by reason, sets, served sets, stage times."""
    c = result.counts
    lines = [
        f"scenarios found {c.get('found', 0)}, kept {c.get('kept', 0)}, "
        f"skipped {c.get('skipped', 0)}",
    ]
    for reason, n in c.get("skipped_by_reason", {}).items():
        lines.append(f"  skipped ({reason}): {n}")
    for t, n in c.get("by_scene_type", {}).items():
        lines.append(f"  {t}: {n}")
    lines.append(f"sets written {len(result.sets)}; not built {len(result.skipped_sets)}")
    for name, why in result.skipped_sets.items():
        lines.append(f"  not built {name}: {why}")
    for scene_type, name in sorted(result.serve.items()):
        lines.append(f"serve {scene_type}: {name}")
    for stage, sec in result.times.seconds.items():
        lines.append(f"time {stage}: {sec:.2f} s")
    lines.append(f"manifest: {result.manifest_path}")
    return "\n".join(lines)
