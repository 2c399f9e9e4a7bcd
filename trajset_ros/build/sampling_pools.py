"""The sampling pools of a build: the held-out split, and the warnings on degenerate sizes.

A seeded share (``--holdout-share``) of each scene type's kept scenes is held out: their
futures go into no sampling pool, and every set is also scored on its cluster's held-out part
(the out-of-sample column; ``all`` holds out the union). The rest, the in-sample pool of a
cluster, is what its sets are sampled from and scored on (the paper's in-sample column). With
share 0 the in-sample pool is the cluster's whole T_full, as in the paper. A speed cluster
(``trajset_ros.sets.clusters``) holds the rows of ``all`` in its scene type and speed bin; the
held-out scenes are the same ones as its scene-type cluster's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from trajset_ros.build.cache import (
    bad_files,
    cached_pool,
    file_record,
    read_checked_json,
    write_checked_json,
)
from trajset_ros.build.config import BuildConfig
from trajset_ros.build.progress import log
from trajset_ros.build.scan import SceneIndex, cluster_rows
from trajset_ros.build.specs import derive_seed
from trajset_ros.core.array_types import NDArrayBool, NDArrayInt
from trajset_ros.core.atomic_io import save_npy_atomic
from trajset_ros.core.constants import CLUSTER_ALL, CLUSTERS, SCENE_TYPES

POOLS_RECORD: Final[str] = "pools.json"


@dataclass(frozen=True)
class SplitPools:
    """The pools of each cluster after the held-out split.

    Attributes:
        sample: cluster -> ``.npy`` of its in-sample futures (the sets index into it).
        holdout: cluster -> ``.npy`` of its held-out futures (clusters with some).
        sizes: cluster -> in-sample pool size (``pool_size`` of its sets).
        holdout_sizes: cluster -> held-out count.
        held_out: (N,) bool over the scene index, True for held-out scenes.
    """

    sample: dict[str, Path]
    holdout: dict[str, Path]
    sizes: dict[str, int]
    holdout_sizes: dict[str, int]
    held_out: NDArrayBool


def holdout_mask(cfg: BuildConfig, index: SceneIndex) -> NDArrayBool:
    """(N,) bool: the seeded share of each scene type's kept scenes held out of sampling.

    Per scene type, ``round(share * n)`` scenes drawn without replacement with the seed
    ``derive_seed(seed, "holdout", scene_type)``.
    """
    mask = np.zeros(len(index.scenario_id), dtype=bool)
    if cfg.holdout_share <= 0.0:
        return mask
    types = np.asarray(index.scene_type)
    for scene_type in SCENE_TYPES:
        rows = np.flatnonzero(types == scene_type)
        n = round(cfg.holdout_share * len(rows))
        if n:
            rng = np.random.default_rng(derive_seed(cfg.seed, "holdout", scene_type))
            mask[rng.choice(rows, size=n, replace=False)] = True
    return mask


def split_pools(
    cfg: BuildConfig, index: SceneIndex, tfull: Mapping[str, Path], stage: Path
) -> SplitPools:
    """Write (or reuse, when they match their recorded checksums) the split pools.

    Args:
        cfg: the build configuration.
        index: the scene index of stage 1.
        tfull: paper cluster -> its ``tfull_<cluster>.npy`` (rows in :meth:`SceneIndex.rows_of`
            order); a speed cluster's futures are taken from ``all``'s.
        stage: the sample stage folder (the split files are written there).

    Returns:
        The pools; with no held-out scene, each paper cluster's in-sample pool is its T_full file.
    """
    held = holdout_mask(cfg, index)
    types = index.scene_type
    sample: dict[str, Path] = {}
    holdout: dict[str, Path] = {}
    sizes: dict[str, int] = {}
    holdout_sizes: dict[str, int] = {}
    names: list[str] = []
    # cluster -> (source T_full file, its rows kept in sample, its rows held out)
    parts: dict[str, tuple[Path, NDArrayInt, NDArrayInt]] = {}
    for c in cfg.clusters.clusters:
        if c in CLUSTERS:
            source, rows = tfull[c], np.arange(len(cluster_rows(types, c)), dtype=np.int64)
            out_of_sample = held[cluster_rows(types, c)]
        else:
            source, rows = tfull[CLUSTER_ALL], index.rows_of(c, cfg.clusters)
            out_of_sample = held[rows]
        sizes[c] = int((~out_of_sample).sum())
        holdout_sizes[c] = int(out_of_sample.sum())
        if c in CLUSTERS and not out_of_sample.any():
            sample[c] = tfull[c]
            continue
        sample[c] = stage / f"pool_{c}.npy"
        names.append(sample[c].name)
        if out_of_sample.any():
            holdout[c] = stage / f"holdout_{c}.npy"
            names.append(holdout[c].name)
        parts[c] = (source, rows[~out_of_sample], rows[out_of_sample])
    record = read_checked_json(stage / POOLS_RECORD)
    bad = bad_files(stage, record) if isinstance(record, dict) and set(record) == set(names) else []
    if bad:
        log(f"stage sample: cached pools in {stage} damaged ({'; '.join(bad)}): recomputed")
    if names and (not isinstance(record, dict) or set(record) != set(names) or bad):
        for c, (source, keep, hold) in parts.items():
            futures = np.asarray(cached_pool(str(source)))
            save_npy_atomic(sample[c], futures[keep])
            if c in holdout:
                save_npy_atomic(holdout[c], futures[hold])
        write_checked_json(stage / POOLS_RECORD, file_record(stage, names))
    return SplitPools(sample, holdout, sizes, holdout_sizes, held)


def degenerate_warnings(sizes: list[int], pool_sizes: Mapping[str, int]) -> list[str]:
    """One line per cluster and size whose in-sample figures cannot be meaningful.

    A set with K more than half of its pool, or scored on fewer than 2K queries (its
    in-sample queries are its pool), has an in-sample LB.minADE near 0: claims between such
    sets are ties.

    Args:
        sizes: the requested set sizes.
        pool_sizes: cluster -> in-sample pool size.

    Returns:
        The warning lines (empty when every size is meaningful).
    """
    lines: list[str] = []
    paper_first = [
        *(c for c in CLUSTERS if c in pool_sizes),
        *(c for c in pool_sizes if c not in CLUSTERS),
    ]
    for c in paper_first:
        n = int(pool_sizes[c])
        for k in sizes:
            if k > n:
                lines.append(
                    f"warning: {c} k={k}: larger than its pool of {n} trajectories: not built"
                )
            elif 2 * k > n:
                lines.append(
                    f"warning: {c} k={k}: more than half of its pool of {n} trajectories "
                    f"(fewer than 2k={2 * k} queries): its in-sample LB figures are degenerate"
                )
    return lines
