"""Stage 3, ``evaluate``: LB metrics and DAC of every set (SPEC 4), cached per set and chunk.

LB.minADE / LB.minFDE / miss rate of each set on its cluster's in-sample queries, of each
T_full set on every cluster's (the paper's "LB.minADE w/ T_full"), and of each scene-type set
on its speed clusters' (the state report's "w/ scene-type set"); the same on the held-out
queries (:mod:`.sampling_pools`, the out-of-sample column). DAC on a seeded sample of
each paper cluster's scenes (a speed cluster's sample: its scenes in its scene-type cluster's
sample, so the state scheme adds no scene to rasterize): each set placed at the scene's focal
pose and tested with the node's exact definition (``trajset_ros.dac.exact``: every point inside
the union of the drivable areas, boundary cells decided by the polygons), so a set's DAC is the
share the node keeps.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.build.cache import (
    CACHE_VERSION,
    cached_pool,
    read_checked_json,
    set_trajectories,
    stage_dir,
    stage_key,
    write_checked_json,
)
from trajset_ros.build.config import BuildConfig
from trajset_ros.build.progress import StageTimes, progress_bar
from trajset_ros.build.sampling_pools import SplitPools
from trajset_ros.build.scan import SceneIndex
from trajset_ros.build.specs import SetSpec, derive_seed
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat64, NDArrayInt
from trajset_ros.core.atomic_io import save_npy_atomic
from trajset_ros.core.constants import CLUSTER_ALL, CLUSTERS
from trajset_ros.core.process_pool import TaskRunner
from trajset_ros.dac.exact import ExactDrivableArea
from trajset_ros.dac.pose_kernel import arc_lengths, dac_mask_exact_at_pose
from trajset_ros.sets.metrics import SetMetrics, query_minima, set_metrics

DAC_CHUNK_SIZE: Final[int] = 16
# Part of the stage's cache key: DAC values of another definition are never reused.
DAC_DEFINITION: Final[str] = "exact-polygons (dac.exact.dac_mask_exact_at_pose)"


@dataclass(frozen=True)
class MetricTask:
    """Evaluate one set on one cluster's queries (picklable).

    Attributes:
        set_pool_path: the in-sample pool of the set's cluster.
        indices_path: the set's cached indices (stage 2).
        query_pool_path: the queries (a cluster's in-sample or held-out pool).
    """

    set_pool_path: str
    indices_path: str
    query_pool_path: str


def _metrics_doc(m: SetMetrics) -> dict[str, float]:
    return {
        "lb_min_ade": float(m.lb_min_ade),
        "lb_min_ade_se": float(m.lb_min_ade_se),
        "lb_min_fde": float(m.lb_min_fde),
        "miss_rate": float(m.miss_rate),
        "num_queries": int(m.num_queries),
    }


def metric_task(task: MetricTask) -> dict[str, float]:
    """LB.minADE, LB.minFDE and miss rate of a set on queries (SPEC 4; stage 3 worker)."""
    traj = set_trajectories(task.set_pool_path, Path(task.indices_path))
    queries = np.asarray(cached_pool(task.query_pool_path))
    return _metrics_doc(set_metrics(traj, queries))


@dataclass(frozen=True)
class SubsetMetricTask:
    """A T_full set on T_full's queries and on every cluster's part of them (picklable).

    Attributes:
        task: the set and T_full's queries (in-sample or held-out).
        subsets: (cluster, ``.npy`` of the positions of its queries among T_full's) pairs.
    """

    task: MetricTask
    subsets: tuple[tuple[str, str], ...]


def subset_metric_task(task: SubsetMetricTask) -> dict[str, dict[str, float]]:
    """Each query's minima once, then the metrics of every subset (stage 3 worker).

    A cluster's queries are a subset of T_full's (the same held-out split), and each query's
    min ADE / FDE to the set does not depend on the other queries, so a subset's metrics are
    the means over its rows of the same minima: no query is searched twice.

    Returns:
        ``""`` (T_full's queries) and each subset's cluster -> its metrics.
    """
    t = task.task
    traj = set_trajectories(t.set_pool_path, Path(t.indices_path))
    min_ade, min_fde = query_minima(traj, np.asarray(cached_pool(t.query_pool_path)))
    out = {"": _metrics_doc(SetMetrics.from_minima(min_ade, min_fde, len(traj)))}
    for cluster, path in task.subsets:
        rows = np.load(path)
        m = SetMetrics.from_minima(min_ade[rows], min_fde[rows], len(traj))
        out[cluster] = _metrics_doc(m)
    return out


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
    """DAC per scene and set: each set placed at the scene's focal pose (SPEC 4; stage 3 worker).

    The node's computation (``AnchorService.answer``): ``ExactDrivableArea.from_map`` once per
    map, then ``dac_mask_exact_at_pose`` of the actor-frame set at the pose, DAC = kept / K.
    The chunk's areas are built once; the sets are then loaded one at a time (and dropped),
    so a worker holds one set, not every set of the build.

    Returns:
        Per scene, set name -> DAC (share of trajectories inside the drivable area).
    """
    areas = [
        ExactDrivableArea.from_map(VectorMap.from_file(map_path), task.resolution_m)
        for map_path, _, _, _ in task.scenes
    ]
    out: list[dict[str, float]] = [{} for _ in task.scenes]
    for name in dict.fromkeys(n for names in task.sets for n in names):
        pool_path, idx_path = task.set_sources[name]
        traj = set_trajectories(pool_path, Path(idx_path))
        arc = arc_lengths(traj)
        for i, ((_, x, y, heading), names) in enumerate(zip(task.scenes, task.sets, strict=True)):
            if name not in names:
                continue
            mask = dac_mask_exact_at_pose(areas[i], traj, x, y, heading, arc)
            k = int(mask.shape[0])
            out[i][name] = float(np.count_nonzero(mask)) / float(k) if k else 0.0
    return [{n: res[n] for n in names} for res, names in zip(out, task.sets, strict=True)]


def dac_sample(cfg: BuildConfig, index: SceneIndex, cluster: str) -> NDArrayInt:
    """The seeded sample of a cluster's scenes used for DAC (row indices, sorted).

    A speed cluster's is the part of its scene-type cluster's sample in its speed bin.
    """
    if cluster not in CLUSTERS:
        parent = cfg.clusters.parent(cluster)
        assert parent is not None  # a speed cluster has its scene-type cluster
        return np.intersect1d(dac_sample(cfg, index, parent), index.rows_of(cluster, cfg.clusters))
    rows = index.rows_of(cluster)
    n = min(cfg.dac_scenes, len(rows))
    rng = np.random.default_rng(derive_seed(cfg.seed, "dac", cluster))
    return np.sort(rng.choice(rows, size=n, replace=False)) if n else rows[:0]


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


def _query_clusters(cfg: BuildConfig, cluster: str) -> tuple[str, ...]:
    """The clusters a set of ``cluster`` is scored on: its own and every descendant's."""
    scheme = cfg.clusters
    if cluster == CLUSTER_ALL:
        return scheme.clusters
    return (cluster, *(c for c in scheme.speed_clusters if scheme.parent(c) == cluster))


HOLDOUT: Final[str] = "holdout"
IN_SAMPLE: Final[str] = "queries"


def _subset_rows(
    stage: Path, index: SceneIndex, cfg: BuildConfig, held: NDArrayBool
) -> dict[tuple[str, str], Path]:
    """(cluster, part) -> ``.npy`` of the positions of its queries among T_full's same part."""
    out: dict[tuple[str, str], Path] = {}
    pos = {IN_SAMPLE: np.cumsum(~held) - 1, HOLDOUT: np.cumsum(held) - 1}
    for c in cfg.clusters.clusters:
        if c == CLUSTER_ALL:
            continue
        rows = index.rows_of(c, cfg.clusters)
        for part, mine in ((IN_SAMPLE, ~held[rows]), (HOLDOUT, held[rows])):
            path = stage / "lb" / f"rows_{c}.{part}.npy"
            save_npy_atomic(path, pos[part][rows[mine]].astype(np.int64))
            out[(c, part)] = path
    return out


def _lb_metrics(
    cfg: BuildConfig,
    times: StageTimes,
    runner: TaskRunner,
    stage: Path,
    index: SceneIndex,
    pools: SplitPools,
    sampled: Mapping[str, SetSpec],
    sample_dir: Path,
) -> dict[tuple[str, str, str], dict[str, float]]:
    """(set, query cluster, part) -> LB metrics of each set on its cluster's queries.

    T_full sets are scored on every cluster's; ``part`` is :data:`IN_SAMPLE` or :data:`HOLDOUT`.
    A T_full set's queries are searched once: every cluster's figures are the means over its
    rows of the same per-query minima (:func:`subset_metric_task`).
    """
    clusters = cfg.clusters.clusters
    queries = {
        IN_SAMPLE: {c: (pools.sample[c], pools.sizes[c]) for c in clusters},
        HOLDOUT: {c: (pools.holdout[c], pools.holdout_sizes[c]) for c in pools.holdout},
    }
    jobs: list[tuple[str, str, str]] = []
    for part, by_cluster in queries.items():
        for name, spec in sampled.items():
            query_clusters = _query_clusters(cfg, spec.cluster)
            jobs.extend(
                (name, q, part) for q in query_clusters if by_cluster.get(q, (None, 0))[1] > 0
            )
    lb: dict[tuple[str, str, str], dict[str, float]] = {}

    def cache_file(name: str, q: str, part: str) -> Path:
        suffix = "" if part == IN_SAMPLE else f".{part}"
        return stage / "lb" / f"{name}@{q}{suffix}.json"

    missing: list[tuple[str, str, str]] = []
    for job in jobs:
        doc = read_checked_json(cache_file(*job))
        if isinstance(doc, dict) and "lb_min_ade_se" in doc:  # older caches lack the SE
            lb[job] = doc
        else:
            missing.append(job)
    # A T_full set's jobs go together: one search of T_full's queries, subsets by rows.
    grouped: dict[tuple[str, str], list[str]] = {}
    single: list[tuple[str, str, str]] = []
    for name, q, part in missing:
        if sampled[name].cluster == CLUSTER_ALL and (name, CLUSTER_ALL, part) in jobs:
            grouped.setdefault((name, part), []).append(q)
        else:
            single.append((name, q, part))
    rows = _subset_rows(stage, index, cfg, pools.held_out) if grouped else {}

    def task_of(name: str, q: str, part: str) -> MetricTask:
        return MetricTask(
            str(pools.sample[sampled[name].cluster]),
            str(sample_dir / f"{name}.npz"),
            str(queries[part][q][0]),
        )

    todo: list[tuple[tuple[str, str, str], MetricTask | SubsetMetricTask]] = [
        (job, task_of(*job)) for job in single
    ]
    for (name, part), qs in grouped.items():
        subsets = tuple((q, str(rows[(q, part)])) for q in qs if q != CLUSTER_ALL)
        todo.append(
            ((name, CLUSTER_ALL, part), SubsetMetricTask(task_of(name, CLUSTER_ALL, part), subsets))
        )

    def cost(item: tuple[tuple[str, str, str], Any]) -> int:
        (name, q, part), _ = item
        return sampled[name].size * queries[part][q][1]

    todo.sort(key=lambda t: -cost(t))  # long tasks first so the pool drains evenly
    bar = progress_bar(
        len(jobs), "stage 3 LB metrics", "eval", cfg.progress, len(jobs) - len(missing)
    )
    for i, res in runner.run(_run_metric_task, enumerate(t for _, t in todo)):
        name, q, part = todo[i][0]
        docs = res if isinstance(todo[i][1], SubsetMetricTask) else {"": res}
        for sub, doc in docs.items():
            job = (name, sub or q, part)
            write_checked_json(cache_file(*job), doc)
            lb[job] = doc
            bar.update(1)
    bar.close()
    times.items["evaluate_lb"] = len(missing)
    return lb


def _run_metric_task(task: MetricTask | SubsetMetricTask) -> Any:
    """One stage-3 metric task of either kind (the pool's one entry point)."""
    if isinstance(task, SubsetMetricTask):
        return subset_metric_task(task)
    return metric_task(task)


def _dac_per_scene(
    cfg: BuildConfig,
    times: StageTimes,
    runner: TaskRunner,
    stage: Path,
    index: SceneIndex,
    samples: Mapping[str, NDArrayInt],
    sampled: Mapping[str, SetSpec],
    sources: Mapping[str, tuple[str, str]],
) -> dict[int, dict[str, float]]:
    """Scene row -> set name -> DAC: every set of cluster c on c's sample, T_full sets on all."""
    scene_rows = sorted({int(r) for c in samples for r in samples[c]})
    per_scene_sets: dict[int, list[str]] = {r: [] for r in scene_rows}
    for c in samples:
        for r in samples[c].tolist():
            for name, spec in sampled.items():
                if spec.cluster in (c, CLUSTER_ALL) and name not in per_scene_sets[r]:
                    per_scene_sets[r].append(name)
    chunks = [scene_rows[i : i + DAC_CHUNK_SIZE] for i in range(0, len(scene_rows), DAC_CHUNK_SIZE)]
    per_scene: dict[int, dict[str, float]] = {}
    todo: list[tuple[int, DacTask]] = []
    for ci, rows in enumerate(chunks):
        doc = read_checked_json(stage / "dac" / f"chunk_{ci:06d}.json")
        if (
            isinstance(doc, dict)
            and doc.get("rows") == rows
            # the same sets per scene (a build with other sizes or samplers has others)
            and [sorted(d) for d in doc.get("dac", [])] == [sorted(per_scene_sets[r]) for r in rows]
        ):
            per_scene.update(zip(rows, doc["dac"], strict=True))
            continue
        pose = index.pose
        task = DacTask(
            scenes=tuple(
                (index.map_path[r], float(pose[r, 0]), float(pose[r, 1]), float(pose[r, 2]))
                for r in rows
            ),
            sets=tuple(tuple(per_scene_sets[r]) for r in rows),
            set_sources={n: sources[n] for r in rows for n in per_scene_sets[r]},
            resolution_m=cfg.dac_resolution_m,
        )
        todo.append((ci, task))
    done = len(scene_rows) - sum(len(chunks[ci]) for ci, _ in todo)
    bar = progress_bar(len(scene_rows), "stage 3 DAC", "scene", cfg.progress, done)
    for ci, res in runner.run(dac_task, todo):
        rows = chunks[ci]
        write_checked_json(stage / "dac" / f"chunk_{ci:06d}.json", {"rows": rows, "dac": res})
        per_scene.update(zip(rows, res, strict=True))
        bar.update(len(rows))
    bar.close()
    times.items["evaluate_dac_scenes"] = sum(len(chunks[ci]) for ci, _ in todo)
    return per_scene


def run_evaluate(
    cfg: BuildConfig,
    cache: Path,
    times: StageTimes,
    runner: TaskRunner,
    index: SceneIndex,
    pools: SplitPools,
    sampled: Mapping[str, SetSpec],
    sample_dir: Path,
) -> dict[str, dict[str, Any]]:
    """Stage 3: displacement metrics and DAC of every set (cached per set / scene chunk).

    Returns:
        Set name -> ``{"queries": {cluster: metrics}, "holdout": {cluster: metrics},
        "dac": {cluster: {mean, se, ...}}}`` (``holdout`` empty with no held-out scene).
    """
    key = stage_key(
        "evaluate",
        CACHE_VERSION,
        sample_dir.name,
        cfg.dac_scenes,
        cfg.dac_resolution_m,
        DAC_DEFINITION,
    )
    stage = stage_dir(cache, "evaluate", key)
    (stage / "lb").mkdir(parents=True, exist_ok=True)
    (stage / "dac").mkdir(parents=True, exist_ok=True)
    lb = _lb_metrics(cfg, times, runner, stage, index, pools, sampled, sample_dir)
    clusters = cfg.clusters.clusters
    samples = {c: dac_sample(cfg, index, c) for c in clusters}
    sources = {
        name: (str(pools.sample[spec.cluster]), str(sample_dir / f"{name}.npz"))
        for name, spec in sampled.items()
    }
    per_scene = _dac_per_scene(cfg, times, runner, stage, index, samples, sampled, sources)
    times.reused["evaluate"] = (
        not times.items["evaluate_lb"] and not times.items["evaluate_dac_scenes"]
    )
    out: dict[str, dict[str, Any]] = {}
    for name, spec in sampled.items():
        queries = {q: lb[(name, q, IN_SAMPLE)] for q in clusters if (name, q, IN_SAMPLE) in lb}
        holdout = {q: lb[(name, q, HOLDOUT)] for q in clusters if (name, q, HOLDOUT) in lb}
        dac: dict[str, Any] = {}
        for c in clusters:
            if spec.cluster not in (c, CLUSTER_ALL, cfg.clusters.parent(c)) or not len(samples[c]):
                continue
            vals = np.array([per_scene[int(r)][name] for r in samples[c]], dtype=np.float64)
            dac[c] = dac_summary(vals)
        out[name] = {"queries": queries, "holdout": holdout, "dac": dac}
    return out
