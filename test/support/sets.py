"""Small real set artifacts for the node's tests and benchmarks: one set per cluster, a manifest.

:func:`write_fixture_sets` writes a two-cluster (``paper``) manifest without a cluster record;
:func:`write_state_fixture_sets` one set per cluster of a ``state`` scheme, recorded.

The sets are vehicle-like futures of :mod:`support.motion_profiles`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final

from support.motion_profiles import generate_futures
from trajset_ros.core.constants import CLUSTER_OF_SCENE_TYPE
from trajset_ros.sets.artifacts import save_set, write_manifest
from trajset_ros.sets.clusters import ClusterScheme
from trajset_ros.sets.provenance import BuildScenes, write_build_scenes

CLUSTERS: Final[tuple[str, ...]] = ("intersection", "non_intersection", "all")
SERVED_CLUSTER: Final[dict[str, str]] = {
    "intersection": "intersection",
    "non_intersection": "non_intersection",
    "unknown": "all",
}
"""Scene type -> the cluster whose set serves it (``unknown``: the set of all scenes)."""
TEST_SET_SIZES: Final[dict[str, int]] = {"intersection": 900, "non_intersection": 700, "all": 800}


def write_fixture_sets(
    root: Path,
    sizes: Mapping[str, int] | int = TEST_SET_SIZES,
    seed: int = 7,
    label: str = "random",
    source: str = "motion_profiles (test)",
) -> Path:
    """Write one set of motion-profile futures per cluster and their manifest under ``root``.

    Sets are made in the clusters' sorted order, the i-th with seed ``seed + i``, named
    ``<cluster>_<label>_k<K>``.

    Args:
        root: the set folder.
        sizes: cluster -> K, or one K for all three clusters.
        seed: seed of the first set.
        label: the name infix.
        source: the manifest's ``source`` note.

    Returns:
        The manifest path.
    """
    by_cluster = dict.fromkeys(CLUSTERS, sizes) if isinstance(sizes, int) else dict(sizes)
    sets = {}
    for i, (cluster, k) in enumerate(sorted(by_cluster.items())):
        name = f"{cluster}_{label}_k{k}"
        sets[name] = save_set(
            root / f"{name}.npz",
            generate_futures(k, seed=seed + i),
            {"cluster": cluster, "sampler": "random", "seed": seed + i, "params": {}},
        )
    names = {s.metadata["cluster"]: n for n, s in sets.items()}
    serve = {scene: names[cluster] for scene, cluster in SERVED_CLUSTER.items()}
    return write_manifest(root, sets, serve, {"source": source})


def write_builder_named_sets(
    root: Path,
    sets: Sequence[tuple[str, str]],
    k: int,
    served_sampler: str,
    used: BuildScenes | None,
) -> Path:
    """Sets named as the builder names them (``<cluster>-<sampler>-k<K>``) and their manifest.

    The i-th (cluster, sampler) set holds ``k`` motion-profile futures of seed i; each scene
    type is served the ``served_sampler`` set of its cluster (``unknown``: ``all``), and
    ``used`` (when given) is recorded as the scenes of the build (``info.build.scenes``).

    Returns:
        The manifest path.
    """
    root.mkdir(parents=True, exist_ok=True)
    written = {}
    for i, (cluster, sampler) in enumerate(sets):
        name = f"{cluster}-{sampler}-k{k}"
        meta = {"cluster": cluster, "sampler": sampler}
        written[name] = save_set(root / f"{name}.npz", generate_futures(k, seed=i), meta)
    serve = {scene: f"{c}-{served_sampler}-k{k}" for scene, c in SERVED_CLUSTER.items()}
    info: dict[str, Any] = {"build": {}}
    if used is not None:
        info["build"]["scenes"] = write_build_scenes(root, used)
    return write_manifest(root, written, serve, info)


def write_state_fixture_sets(
    root: Path, scheme: ClusterScheme, k: int = 300, seed: int = 11
) -> Path:
    """One set of ``k`` motion-profile futures per cluster of ``scheme`` and its manifest.

    The i-th cluster of ``scheme.clusters`` gets seed ``seed + i`` and the name
    ``<cluster>-random-k<k>``; every serve key is served its own cluster's set (``unknown``:
    ``all``), and the scheme is recorded with ``served_by``.

    Returns:
        The manifest path.
    """
    root.mkdir(parents=True, exist_ok=True)
    sets = {}
    for i, cluster in enumerate(scheme.clusters):
        name = f"{cluster}-random-k{k}"
        meta = {"cluster": cluster, "sampler": "random", "seed": seed + i, "params": {}}
        sets[name] = save_set(root / f"{name}.npz", generate_futures(k, seed=seed + i), meta)
    serve = {t: f"{c}-random-k{k}" for t, c in CLUSTER_OF_SCENE_TYPE.items()}
    serve.update({c: f"{c}-random-k{k}" for c in scheme.speed_clusters})
    served_by = {
        c: {"set": f"{c}-random-k{k}", "cluster": c, "fallback": None} for c in scheme.clusters
    }
    clusters = {**scheme.to_dict(), "served_by": served_by}
    return write_manifest(root, sets, serve, {"source": "motion_profiles (test)"}, clusters)
