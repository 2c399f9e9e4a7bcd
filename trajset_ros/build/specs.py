"""The sets of a build and their seeds: :class:`SetSpec`, seeds derived from the configuration.

Every seed is a sha256 of the base seed and a label (never Python's salted ``hash``, never a
time or a worker id), so a build started again draws exactly the same sets.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any, Final

from trajset_ros.build.config import BuildConfig
from trajset_ros.sets.registry import TAU_SAMPLERS, sampler_spec

# The samplers whose set is a random draw: ``--random-seeds N`` keeps the best of N draws.
RANDOM_FAMILY: Final[frozenset[str]] = frozenset({"random", "random-threshold", "rids"})


@dataclass(frozen=True)
class SetSpec:
    """One set to build.

    Attributes:
        cluster: a cluster of the build's scheme (``non_intersection``, ``intersection``,
            ``all``, or a speed cluster such as ``intersection_v05-10``).
        sampler: sampler name.
        size: requested size k.
        tau: threshold for the samplers that take one (None otherwise).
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


def set_seeds(base_seed: int, cluster: str, size: int, n: int) -> tuple[int, ...]:
    """The n seeds drawn for a random-family set: :func:`set_seed` first, then derived ones.

    The first is the one-seed build's seed, so ``--random-seeds 1`` draws the same sets.
    """
    first = set_seed(base_seed, cluster, size)
    rest = (derive_seed(base_seed, "set", cluster, int(size), "draw", j) for j in range(1, n))
    return (first, *rest)


def set_specs(cfg: BuildConfig) -> list[SetSpec]:
    """Every set of a build, in a fixed order (cluster, sampler, size, tau).

    Args:
        cfg: the build configuration.

    Returns:
        One spec per cluster of the scheme (``cfg.clusters``), sampler, size and (for the
        samplers that take one) tau.
    """
    out: list[SetSpec] = []
    for cluster in cfg.clusters.clusters:
        for sampler in cfg.samplers:
            for size in cfg.set_sizes:
                if sampler in TAU_SAMPLERS:
                    out.extend(SetSpec(cluster, sampler, size, float(t)) for t in cfg.taus)
                else:
                    out.append(SetSpec(cluster, sampler, size))
    return out


def sampler_params(cfg: BuildConfig, spec: SetSpec) -> dict[str, Any]:
    """Extra keyword arguments of ``registry.sample`` for a spec (only those it takes)."""
    params = sampler_spec(spec.sampler).params
    if "eps" in params:
        return {"eps": float(cfg.covernet_eps_m)}
    if "anchors" in params and cfg.kmeans_anchors != "medoid":
        return {"anchors": cfg.kmeans_anchors}
    return {}
