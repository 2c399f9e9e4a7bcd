"""The served set and the baselines of one evaluation run, all at the served size K.

========================= ==================================================================
method                    what it serves for a scene
========================= ==================================================================
``served``                the node's answer: the set of the scene type, placed, DAC-pruned
``all_scenes``            the T_full set of the same sampler and size, pruned the same way
``unpruned``              the served set without DAC
``equal_count``           a seeded random subset of the unpruned served set, of the kept count
``oracle_tag``            the set served for the true future's cluster, pruned the same way
``covernet``              the epsilon-cover set of the served cluster and size, pruned (where
                          the manifest has one)
``constant_velocity``     one trajectory extrapolated from the t=49 velocity
========================= ==================================================================

Set names follow the builder's ``<cluster>-<sampler>[-tau<t>]-k<size>``; the baselines are
looked up in the manifest by that name, with the served set's cluster prefix replaced.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_OF_SCENE_TYPE,
    SCENE_TYPE_OF_CLUSTER,
    SCENE_TYPES,
)
from trajset_ros.core.errors import TrajsetError
from trajset_ros.sets.artifacts import ArtifactError, Manifest, TrajectorySet, load_set

SERVED: Final[str] = "served"
ALL_SCENES: Final[str] = "all_scenes"
UNPRUNED: Final[str] = "unpruned"
EQUAL_COUNT: Final[str] = "equal_count"
ORACLE_TAG: Final[str] = "oracle_tag"
COVERNET: Final[str] = "covernet"
CONSTANT_VELOCITY: Final[str] = "constant_velocity"
METHODS: Final[tuple[str, ...]] = (
    SERVED,
    ALL_SCENES,
    UNPRUNED,
    EQUAL_COUNT,
    ORACLE_TAG,
    COVERNET,
    CONSTANT_VELOCITY,
)
COVERNET_SAMPLER: Final[str] = "covernet"


class MethodSetsError(TrajsetError):
    """A manifest whose sets the evaluation needs are missing; the message names the file."""


@dataclass(frozen=True)
class MethodSets:
    """The sets each method serves, per scene type.

    Attributes:
        served: scene type -> the set the node serves.
        all_scenes: scene type -> the T_full set of the served set's sampler and size.
        covernet: scene type -> the cover set of the served cluster and size (absent: none).
        oracle: cluster (``intersection`` / ``non_intersection``) -> the set served for it.
    """

    served: dict[str, TrajectorySet]
    all_scenes: dict[str, TrajectorySet]
    covernet: dict[str, TrajectorySet]
    oracle: dict[str, TrajectorySet]

    def names(self) -> dict[str, dict[str, str]]:
        """Method -> scene type (or cluster) -> set name, for the outputs."""
        return {
            SERVED: {t: s.name for t, s in self.served.items()},
            ALL_SCENES: {t: s.name for t, s in self.all_scenes.items()},
            COVERNET: {t: s.name for t, s in self.covernet.items()},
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


def _load(manifest: Manifest, name: str, cache: dict[str, TrajectorySet]) -> TrajectorySet:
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
    for scene_type in SCENE_TYPES:
        name = manifest.serve[scene_type]
        served[scene_type] = _load(manifest, name, cache)
        cluster = str(manifest.sets[name].get("cluster"))
        all_name = sibling_name(name, cluster, CLUSTER_ALL)
        if all_name not in manifest.sets:
            raise MethodSetsError(
                f"{where}: no T_full set {all_name!r} for the all_scenes baseline of {name!r}"
            )
        all_scenes[scene_type] = _load(manifest, all_name, cache)
        cover_cluster = CLUSTER_OF_SCENE_TYPE[scene_type] if cluster != CLUSTER_ALL else cluster
        cover_name = sibling_name(name, cluster, cover_cluster, COVERNET_SAMPLER)
        if cover_name in manifest.sets:
            covernet[scene_type] = _load(manifest, cover_name, cache)
    oracle = {c: served[t] for c, t in SCENE_TYPE_OF_CLUSTER.items()}
    return MethodSets(served=served, all_scenes=all_scenes, covernet=covernet, oracle=oracle)
