"""Stage 2, ``sample``: one set per cluster, sampler, size and tau, cached per set.

The clusters are M_0 ``non_intersection``, M_1 ``intersection``, ``all`` (T_full) and, for the
``state`` scheme, each scene type x speed bin (``trajset_ros.sets.clusters``). A set
is sampled from its cluster's in-sample pool (:mod:`.sampling_pools`) and cached as its indices into
that pool (or the reason it could not be built), so a killed stage resumes at the first set
it had not finished. With ``--random-seeds N`` the Ran-Samp set of each (cluster, size) is
drawn with each of N seeds and the seed of lowest LB.minADE on the pool is kept (the paper's
Ran-Samp protocol: "we report the lowest value, as it exhibits a variance of +-2%"); the
thresholded and RIDS sets of that (cluster, size) are drawn with the same seed, so each is the
Ran-Samp set it is tabulated against, thinned or refilled (:func:`ransamp_seed`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from trajset_ros.build.cache import (
    CACHE_VERSION,
    cached_pool,
    load_npz,
    save_checked_npz,
    stage_dir,
    stage_key,
)
from trajset_ros.build.config import BuildConfig
from trajset_ros.build.progress import StageTimes, progress_bar
from trajset_ros.build.specs import RANDOM_FAMILY, SetSpec, sampler_params, set_seeds, set_specs
from trajset_ros.core.array_types import NDArrayFloat
from trajset_ros.core.process_pool import TaskRunner
from trajset_ros.sets.metrics import set_metrics
from trajset_ros.sets.registry import sample


@dataclass(frozen=True)
class SampleTask:
    """One set to sample (picklable).

    Attributes:
        spec: the set.
        pool_path: the cluster's in-sample pool ``.npy``.
        seeds: the seeds to draw with (:func:`~trajset_ros.build.specs.set_seeds`); with more
            than one, the seed of the Ran-Samp draw of lowest LB.minADE (:func:`ransamp_seed`).
        params: the sampler's extra options.
    """

    spec: SetSpec
    pool_path: str
    seeds: tuple[int, ...]
    params: dict[str, Any]


def sample_task(task: SampleTask) -> dict[str, Any]:
    """Sample one set (stage 2 worker).

    Returns:
        ``indices`` (K,) int64 into the cluster's in-sample pool and ``info`` (the sampler's
        report, with ``protocol``: the seeds drawn and LB.minADE of each), or ``error`` when
        the sampler refused (e.g. fewer candidates than k).
    """
    pool = np.asarray(cached_pool(task.pool_path))
    spec = task.spec
    if pool.shape[0] < spec.size:
        return {"error": f"the cluster has {pool.shape[0]} trajectories, fewer than k={spec.size}"}
    kwargs = dict(task.params)
    if spec.tau is not None:
        kwargs["tau"] = spec.tau
    seed = task.seeds[0]
    protocol: dict[str, Any] = {"random_seeds": len(task.seeds)}
    if len(task.seeds) > 1:
        seed, protocol = ransamp_seed(pool, spec.size, task.seeds)
    try:
        res = sample(spec.sampler, pool, spec.size, seed, **kwargs)
    except ValueError as exc:
        return {"error": f"{spec.sampler}: {exc}"}
    info = {k: _jsonable(v) for k, v in dict(res.info).items()}
    info["protocol"] = protocol
    out = {"indices": np.asarray(res.indices, dtype=np.int64), "info": info}
    if res.trajectories is not None:  # anchors that are not pool members (kmeans centroids)
        out["trajectories"] = np.asarray(res.trajectories, dtype=np.float32)
    return out


def ransamp_seed(
    pool: NDArrayFloat, size: int, seeds: tuple[int, ...]
) -> tuple[int, dict[str, Any]]:
    """The seed of a (cluster, size)'s Ran-Samp draw of lowest LB.minADE on its pool.

    One choice per (cluster, size), made on Ran-Samp (``random``) and shared by its
    ``random-threshold`` and ``rids`` sets: the paper picks the best seed for Ran-Samp, and
    Tables 1, 3 and 4 tabulate the thresholded and RIDS sets against that Ran-Samp set.

    Args:
        pool: (N, T, 2) the cluster's in-sample pool.
        size: the nominal size k.
        seeds: the seeds drawn (:func:`~trajset_ros.build.specs.set_seeds`), more than one.

    Returns:
        The chosen seed and the protocol recorded in the set's metadata: ``random_seeds``,
        ``chosen_seed``, ``chosen_on`` (``random``), the Ran-Samp draws' ``lb_min_ade_by_seed``
        and their ``spread_pct``.
    """
    ades = [
        float(set_metrics(pool[np.sort(sample("random", pool, size, s).indices)], pool).lb_min_ade)
        for s in seeds
    ]
    best = int(np.argmin(ades))  # the first of equal values: deterministic
    low, high = min(ades), max(ades)
    return int(seeds[best]), {
        "random_seeds": len(seeds),
        "chosen_seed": int(seeds[best]),
        "chosen_on": "random",
        "lb_min_ade_by_seed": ades,
        "spread_pct": 100.0 * (high - low) / low if low > 0.0 else None,
    }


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


def sample_stage(cfg: BuildConfig, cache: Path, scan_key: str) -> Path:
    """The folder of stage 2, keyed on stage 1 and every option that changes a sampled set."""
    key = stage_key(
        "sample",
        CACHE_VERSION,
        scan_key,
        cfg.seed,
        cfg.covernet_eps_m,
        float(cfg.holdout_share),
        int(cfg.random_seeds),
        # best-of-N seeds: one choice per (cluster, size) made on Ran-Samp (issue 26)
        *(["seed-choice: ransamp"] if cfg.random_seeds > 1 else []),
        # the paper scheme keeps its key (its pools are the scan's T_full files)
        *([list(cfg.clusters.speed_edges_mps)] if cfg.clusters.speed_edges_mps else []),
        # the maneuver scheme's pools also depend on the turn threshold (issue 23)
        *([f"maneuver: {cfg.clusters.turn_deg}"] if cfg.clusters.by_maneuver else []),
        # kmeans anchors other than the default medoids (issue 28)
        *([f"kmeans-anchors: {cfg.kmeans_anchors}"] if cfg.kmeans_anchors != "medoid" else []),
    )
    return stage_dir(cache, "sample", key)


def run_sample(
    cfg: BuildConfig,
    times: StageTimes,
    runner: TaskRunner,
    pools: Mapping[str, Path],
    stage: Path,
) -> tuple[dict[str, SetSpec], dict[str, str]]:
    """Stage 2: sample every set of the build (cached per set).

    Args:
        cfg: the build configuration.
        times: the run's stage times (updated).
        runner: the pool.
        pools: cluster -> its in-sample pool file.
        stage: the stage's folder (:func:`sample_stage`).

    Returns:
        Built set name -> spec (in :func:`~trajset_ros.build.specs.set_specs` order) and not
        built set name -> reason.
    """
    specs = set_specs(cfg)
    sampled: dict[str, SetSpec] = {}
    skipped: dict[str, str] = {}
    todo: list[tuple[int, SampleTask]] = []
    for i, spec in enumerate(specs):
        cached = load_npz(stage / f"{spec.name}.npz")
        if cached is not None:
            if "error" in cached:
                skipped[spec.name] = str(cached["error"])
            else:
                sampled[spec.name] = spec
            continue
        n = cfg.random_seeds if spec.sampler in RANDOM_FAMILY else 1
        seeds = set_seeds(cfg.seed, spec.cluster, spec.size, n)
        todo.append(
            (i, SampleTask(spec, str(pools[spec.cluster]), seeds, sampler_params(cfg, spec)))
        )
    times.reused["sample"] = not todo
    bar = progress_bar(len(specs), "stage 2 sample", "set", cfg.progress, len(specs) - len(todo))
    for i, res in runner.run(sample_task, todo):
        spec = specs[i]
        path = stage / f"{spec.name}.npz"
        if "error" in res:
            save_checked_npz(path, error=np.array(res["error"]))
            skipped[spec.name] = res["error"]
        else:
            info = np.array(json.dumps(res["info"], sort_keys=True))
            extra = {"trajectories": res["trajectories"]} if "trajectories" in res else {}
            save_checked_npz(path, indices=res["indices"], info=info, **extra)
            sampled[spec.name] = spec
        bar.update(1)
    bar.close()
    times.items["sample"] = len(todo)
    order = {s.name: i for i, s in enumerate(specs)}
    sampled = dict(sorted(sampled.items(), key=lambda kv: order[kv[0]]))
    return sampled, dict(sorted(skipped.items()))
