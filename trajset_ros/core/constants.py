"""Constants of the AV2 motion-forecasting layout and of the paper's setting (SPEC section 2)."""

from typing import Final

SAMPLE_RATE_HZ: Final[float] = 10.0
NUM_OBSERVED_STEPS: Final[int] = 50
NUM_FUTURE_STEPS: Final[int] = 60
NUM_TOTAL_STEPS: Final[int] = NUM_OBSERVED_STEPS + NUM_FUTURE_STEPS
CURRENT_STEP: Final[int] = NUM_OBSERVED_STEPS - 1  # t = 49, the last observed step

SCENE_INTERSECTION: Final[str] = "intersection"
SCENE_NON_INTERSECTION: Final[str] = "non_intersection"
SCENE_UNKNOWN: Final[str] = "unknown"
SCENE_TYPES: Final[tuple[str, str, str]] = (
    SCENE_NON_INTERSECTION,
    SCENE_INTERSECTION,
    SCENE_UNKNOWN,
)

# Cluster names of set artifacts: M_0, M_1 and the set sampled from all scenes (T_full). The
# state scheme's scene type x speed bin clusters are built on these (trajset_ros.sets.clusters).
CLUSTER_NON_INTERSECTION: Final[str] = "non_intersection"
CLUSTER_INTERSECTION: Final[str] = "intersection"
CLUSTER_ALL: Final[str] = "all"
CLUSTERS: Final[tuple[str, str, str]] = (
    CLUSTER_NON_INTERSECTION,
    CLUSTER_INTERSECTION,
    CLUSTER_ALL,
)


def scene_type_name(tag: int | None) -> str:
    """Name of an Algorithm 1 scene tag.

    Args:
        tag: 1 (intersection), 0 (non-intersection) or None (no candidate lane).

    Returns:
        One of ``intersection``, ``non_intersection``, ``unknown``.
    """
    if tag is None:
        return SCENE_UNKNOWN
    return SCENE_INTERSECTION if tag == 1 else SCENE_NON_INTERSECTION


# The one mapping between scene types (Algorithm 1's tag) and the clusters that serve them:
# M_0 serves non-intersection scenes, M_1 intersection scenes; "unknown" (no candidate lane) is
# served the set sampled from all scenes (T_full).
CLUSTER_OF_SCENE_TYPE: Final[dict[str, str]] = {
    SCENE_NON_INTERSECTION: CLUSTER_NON_INTERSECTION,
    SCENE_INTERSECTION: CLUSTER_INTERSECTION,
    SCENE_UNKNOWN: CLUSTER_ALL,
}
SCENE_TYPE_OF_CLUSTER: Final[dict[str, str]] = {
    CLUSTER_NON_INTERSECTION: SCENE_NON_INTERSECTION,
    CLUSTER_INTERSECTION: SCENE_INTERSECTION,
}
"""Scene type whose scenes make up each scene-specific cluster (``all`` takes every scene)."""
