"""The served set and the baselines of one evaluation run, all at the served size K.

========================= ==================================================================
method                    what it serves for a scene
========================= ==================================================================
``served``                the node's answer: the set of the scene's cluster (scene type x
                          speed bin of a ``state`` manifest), placed, DAC-pruned
``all_scenes``            the T_full set of the builder's fixed-rank sampler at the same size
                          (the one it served before any ``trajset choose``), pruned the same
                          way
``unpruned``              the served set without DAC
``equal_count``           a seeded random subset of the unpruned served set, of the kept count
``oracle_tag``            the set served for the true future's scene type at the same speed
                          bin, pruned the same way
``covernet``              the epsilon-cover set of the served cluster and size, pruned (where
                          the manifest has one)
``kmeans``                the k-means++ set (the MultiPath / MTR anchor peer) sampled from
                          T_full at the served size, pruned the same way (where the manifest
                          has one)
``constant_velocity``     one trajectory extrapolated from the t=49 velocity
========================= ==================================================================

Set names follow the builder's ``<cluster>-<sampler>[-tau<t>]-k<size>``; the baselines are
looked up in the manifest by that name, with the served set's cluster prefix replaced. Every
method's sets are keyed by the manifest's serve keys (``ClusterScheme.serve_key``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

from trajset_ros.core.constants import CLUSTER_ALL, SCENE_UNKNOWN
from trajset_ros.core.errors import TrajsetError
from trajset_ros.sets.artifacts import ArtifactError, Manifest, TrajectorySet, load_set
from trajset_ros.sets.clusters import ClusterScheme

SERVED: Final[str] = "served"
ALL_SCENES: Final[str] = "all_scenes"
UNPRUNED: Final[str] = "unpruned"
EQUAL_COUNT: Final[str] = "equal_count"
ORACLE_TAG: Final[str] = "oracle_tag"
COVERNET: Final[str] = "covernet"
KMEANS: Final[str] = "kmeans"
CONSTANT_VELOCITY: Final[str] = "constant_velocity"
METHODS: Final[tuple[str, ...]] = (
    SERVED,
    ALL_SCENES,
    UNPRUNED,
    EQUAL_COUNT,
    ORACLE_TAG,
    COVERNET,
    KMEANS,
    CONSTANT_VELOCITY,
)
COVERNET_SAMPLER: Final[str] = "covernet"
KMEANS_SAMPLER: Final[str] = "kmeans"


class MethodSetsError(TrajsetError):
    """A manifest whose sets the evaluation needs are missing; the message names the file."""


@dataclass(frozen=True)
class MethodSets:
    """The sets each method serves, per serve key (scene type or speed cluster).

    Attributes:
        served: serve key -> the set the node serves.
        all_scenes: serve key -> the T_full set of the served set's sampler and size.
        covernet: serve key -> the cover set of the served set's cluster and size (absent:
            none).
        oracle: serve key of a known scene type (``intersection``, ``non_intersection`` and
            their speed clusters) -> the set served for it.
        scheme: the manifest's cluster scheme.
        kmeans: serve key -> the T_full k-means set of the served set's size (absent: none).
    """

    served: dict[str, TrajectorySet]
    all_scenes: dict[str, TrajectorySet]
    covernet: dict[str, TrajectorySet]
    oracle: dict[str, TrajectorySet]
    scheme: ClusterScheme = field(default_factory=ClusterScheme.paper)
    kmeans: dict[str, TrajectorySet] = field(default_factory=dict)

    def names(self) -> dict[str, dict[str, str]]:
        """Method -> serve key -> set name, for the outputs."""
        return {
            SERVED: {t: s.name for t, s in self.served.items()},
            ALL_SCENES: {t: s.name for t, s in self.all_scenes.items()},
            COVERNET: {t: s.name for t, s in self.covernet.items()},
            KMEANS: {t: s.name for t, s in self.kmeans.items()},
            ORACLE_TAG: {c: s.name for c, s in self.oracle.items()},
        }


def sibling_name(name: str, cluster: str, to_cluster: str, sampler: str | None = None) -> str:
    """The name of the set of another cluster (and sampler) at the same size.

    Args:
        name: a builder set name ``<cluster>-<sampler>[-tau<t>]-k<size>``.
        cluster: its cluster.
        to_cluster: the cluster wanted.
        sampler: the sampler wanted (None: the same, tau kept).

    Returns:
        The sibling's name.

    Raises:
        MethodSetsError: ``name`` does not follow the builder's pattern.
    """
    prefix = f"{cluster}-"
    head, sep, size = name.rpartition("-k")
    if not name.startswith(prefix) or not sep or not size.isdigit():
        raise MethodSetsError(f"set {name!r}: not a '<cluster>-<sampler>-k<size>' name")
    rest = head[len(prefix) :] if sampler is None else sampler
    return f"{to_cluster}-{rest}-k{size}"


def load_listed_set(
    manifest: Manifest, name: str, cache: dict[str, TrajectorySet]
) -> TrajectorySet:
    """A set the manifest lists, loaded once into ``cache`` and checked against its sha256.

    Raises:
        MethodSetsError: the file is missing or corrupt, or its sha256 differs.
    """
    if name not in cache:
        entry = manifest.sets[name]
        path = manifest.root / str(entry.get("file", ""))
        try:
            loaded = load_set(path)
        except ArtifactError as exc:
            raise MethodSetsError(str(exc)) from None
        if loaded.metadata.get("sha256") != entry.get("sha256"):
            raise MethodSetsError(f"{path}: sha256 differs from the manifest")
        cache[name] = loaded
    return cache[name]


def fixed_rank_serve(manifest: Manifest) -> dict[str, str]:
    """Serve key -> the set the builder's fixed rank serves (kept by ``trajset choose``)."""
    choice = manifest.info.get("serve_choice")
    if isinstance(choice, dict) and isinstance(choice.get("fixed_rank_serve"), dict):
        fixed = {str(k): str(v) for k, v in choice["fixed_rank_serve"].items()}
        if all(v in manifest.sets for v in fixed.values()):
            return fixed
    return dict(manifest.serve)


def method_sets(manifest: Manifest) -> MethodSets:
    """Resolve every method's sets in a manifest (each file loaded and verified once).

    Raises:
        MethodSetsError: a served or T_full set missing from the manifest or its folder.
    """
    cache: dict[str, TrajectorySet] = {}
    where = manifest.root / "manifest.json"
    served: dict[str, TrajectorySet] = {}
    all_scenes: dict[str, TrajectorySet] = {}
    covernet: dict[str, TrajectorySet] = {}
    kmeans: dict[str, TrajectorySet] = {}
    scheme = manifest.scheme
    fixed = fixed_rank_serve(manifest)
    for key in scheme.serve_keys:
        name = manifest.serve[key]
        served[key] = load_listed_set(manifest, name, cache)
        cluster = str(manifest.sets[name].get("cluster"))
        base = fixed.get(key, name)  # the all_scenes baseline does not move with a choice
        all_name = sibling_name(base, str(manifest.sets[base].get("cluster")), CLUSTER_ALL)
        if all_name not in manifest.sets:
            raise MethodSetsError(
                f"{where}: no T_full set {all_name!r} for the all_scenes baseline of {name!r}"
            )
        all_scenes[key] = load_listed_set(manifest, all_name, cache)
        cover_name = sibling_name(name, cluster, cluster, COVERNET_SAMPLER)
        if cover_name in manifest.sets:
            covernet[key] = load_listed_set(manifest, cover_name, cache)
        kmeans_name = sibling_name(name, cluster, CLUSTER_ALL, KMEANS_SAMPLER)
        if kmeans_name in manifest.sets:
            kmeans[key] = load_listed_set(manifest, kmeans_name, cache)
    oracle = {k: s for k, s in served.items() if k != SCENE_UNKNOWN}
    return MethodSets(served, all_scenes, covernet, oracle, scheme, kmeans)
