"""Stage 2, ``sample``: one set per cluster, sampler, size and tau, cached per set.

The clusters are M_0 ``non_intersection``, M_1 ``intersection`` and ``all`` (T_full). A set
is cached as its indices into the cluster's T_full (or the reason it could not be built), so
a killed stage resumes at the first set it had not finished.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from trajset_ros.build.cache import cached_pool, load_npz, stage_dir, stage_key
from trajset_ros.build.config import BuildConfig
from trajset_ros.build.progress import StageTimes, progress_bar
from trajset_ros.build.specs import SetSpec, sampler_params, set_seed, set_specs
from trajset_ros.core.atomic_io import save_npz_atomic
from trajset_ros.core.pool import TaskRunner
from trajset_ros.sets.registry import sample


@dataclass(frozen=True)
class SampleTask:
    """One set to sample (picklable).

    Attributes:
        spec: the set.
        pool_path: the cluster's ``tfull_<cluster>.npy``.
        seed: the set's seed (:func:`~trajset_ros.build.specs.set_seed`).
        params: the sampler's extra options.
    """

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
    pool = np.asarray(cached_pool(task.pool_path))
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


def run_sample(
    cfg: BuildConfig,
    cache: Path,
    times: StageTimes,
    runner: TaskRunner,
    pools: Mapping[str, Path],
    scan_key: str,
) -> tuple[dict[str, SetSpec], dict[str, str], Path]:
    """Stage 2: sample every set of the build (cached per set).

    Args:
        cfg: the build configuration.
        cache: the cache root.
        times: the run's stage times (updated).
        runner: the pool.
        pools: cluster -> its T_full file.
        scan_key: the cache key of stage 1.

    Returns:
        Built set name -> spec (in :func:`~trajset_ros.build.specs.set_specs` order), not
        built set name -> reason, and the stage's folder.
    """
    specs = set_specs(cfg)
    stage = stage_dir(cache, "sample", stage_key("sample", scan_key, cfg.seed, cfg.covernet_eps_m))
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
        seed = set_seed(cfg.seed, spec.cluster, spec.size)
        todo.append(
            (i, SampleTask(spec, str(pools[spec.cluster]), seed, sampler_params(cfg, spec)))
        )
    times.reused["sample"] = not todo
    bar = progress_bar(len(specs), "stage 2 sample", "set", cfg.progress, len(specs) - len(todo))
    for i, res in runner.run(sample_task, todo):
        spec = specs[i]
        path = stage / f"{spec.name}.npz"
        if "error" in res:
            save_npz_atomic(path, error=np.array(res["error"]))
            skipped[spec.name] = res["error"]
        else:
            info = np.array(json.dumps(res["info"], sort_keys=True))
            save_npz_atomic(path, indices=res["indices"], info=info)
            sampled[spec.name] = spec
        bar.update(1)
    bar.close()
    times.items["sample"] = len(todo)
    order = {s.name: i for i, s in enumerate(specs)}
    sampled = dict(sorted(sampled.items(), key=lambda kv: order[kv[0]]))
    return sampled, dict(sorted(skipped.items())), stage
