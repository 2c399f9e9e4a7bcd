"""The one sampler registry: name, paper title, whether tau applies, options, function.

Every sampler list in the package (the builder's choices and defaults, which set a cluster
serves, the report's order and titles) is derived from :data:`SAMPLER_SPECS`; the set sizes
of SPEC section 4 live here too. :func:`sample` validates the arguments and dispatches.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat64
from trajset_ros.core.validation import (
    TrajectoryArrayError,
    check_count,
    check_positive,
    check_trajectories,
)
from trajset_ros.sets import samplers
from trajset_ros.sets.kmeans import KMEANS_PARAMS, sample_kmeans
from trajset_ros.sets.samplers import DEFAULT_TAU_M, SampleResult

SamplerFn = Callable[[NDArrayFloat64, int, int, float, dict[str, Any]], SampleResult]

SET_SIZES: Final[tuple[int, ...]] = (1000, 1500, 2000, 2500, 3000, 4000, 5000)


@dataclass(frozen=True)
class SamplerSpec:
    """One sampler of SPEC section 4.

    Attributes:
        name: CLI and artifact name.
        title: the paper's name for it (report tables and figures).
        takes_tau: whether the de-duplication threshold tau applies (one set per tau).
        params: the options it accepts besides tau.
        function: ``(pool (N, 60, 2) float64, k, seed, tau, params) -> SampleResult``.
        default_build: built by ``trajset build`` when no ``--samplers`` is given.
        serve_rank: preference when choosing the set a cluster serves (lower first) without
            tuning data (``trajset choose`` ranks on tuning windows instead).
        paper: one of the paper's samplers (False: a peer method, labelled so in the report).
    """

    name: str
    title: str
    takes_tau: bool
    params: frozenset[str]
    function: SamplerFn
    default_build: bool
    serve_rank: int
    paper: bool = True


# Report order: the paper's Table 1 rows, then the peer methods (not the paper's).
SAMPLER_SPECS: Final[tuple[SamplerSpec, ...]] = (
    SamplerSpec(
        "metric",
        "Metric Driven",
        False,
        frozenset({"num_queries", "candidates_per_step", "delta"}),
        samplers.sample_metric,
        True,
        3,
    ),
    SamplerSpec("random", "Ran-Samp", False, frozenset(), samplers.sample_random, True, 2),
    SamplerSpec(
        "random-threshold",
        "Ran-Samp",
        True,
        frozenset(),
        samplers.sample_random_threshold,
        True,
        1,
    ),
    SamplerSpec("rids", "RIDS", True, frozenset({"allow_short"}), samplers.sample_rids, True, 0),
    SamplerSpec(
        "covernet",
        "CoverNet",
        False,
        frozenset({"eps", "universe_size"}),
        samplers.sample_covernet,
        False,
        4,
    ),
    # The MultiPath / MTR anchor peer (k-means++ on the futures): not one of the paper's.
    SamplerSpec("kmeans", "k-means++ (peer)", False, KMEANS_PARAMS, sample_kmeans, True, 5, False),
)
SPECS_BY_NAME: Final[dict[str, SamplerSpec]] = {s.name: s for s in SAMPLER_SPECS}
SAMPLERS: Final[tuple[str, ...]] = tuple(s.name for s in SAMPLER_SPECS)
DEFAULT_SAMPLERS: Final[tuple[str, ...]] = tuple(s.name for s in SAMPLER_SPECS if s.default_build)
TAU_SAMPLERS: Final[frozenset[str]] = frozenset(s.name for s in SAMPLER_SPECS if s.takes_tau)
SERVE_PREFERENCE: Final[tuple[str, ...]] = tuple(
    s.name for s in sorted(SAMPLER_SPECS, key=lambda s: s.serve_rank)
)


def sampler_spec(name: str) -> SamplerSpec:
    """The spec of a sampler.

    Raises:
        TrajectoryArrayError: unknown name.
    """
    try:
        return SPECS_BY_NAME[name]
    except KeyError:
        raise TrajectoryArrayError(
            f"name: unknown sampler {name!r}; expected one of {SAMPLERS}"
        ) from None


def method_title(sampler: str, tau: float | None) -> str:
    """Display name of a method (sampler at a tau), in the paper's words."""
    spec = SPECS_BY_NAME.get(sampler)
    title = spec.title if spec is not None else sampler
    if sampler == "random-threshold" and tau is not None:
        return f"Ran-Samp@{tau:g}m"
    return f"{title} ({tau:g}m)" if tau is not None else title


def sample(
    name: str,
    pool: NDArrayFloat,
    k: int,
    seed: int,
    tau: float = DEFAULT_TAU_M,
    **params: Any,
) -> SampleResult:
    """Sample a set of size k from a pool with one of :data:`SAMPLERS`.

    Args:
        name: sampler name, one of :data:`SAMPLERS`.
        pool: (N, T, 2) trajectories (a cluster's T_full).
        k: requested set size (1 <= k <= N).
        seed: seed (the same seed gives the same set).
        tau: duplicate threshold of ``random-threshold`` and ``rids`` (metres, > 0).
        **params: sampler options: ``rids``: ``allow_short`` (bool, default False);
            ``covernet``: ``eps`` (2.0), ``universe_size`` (20000); ``metric``:
            ``num_queries`` (10000), ``candidates_per_step`` (default from delta), ``delta``
            (0.05); ``kmeans``: ``max_iter`` (25), ``tol`` (1e-4), ``init_sample`` (20000),
            ``pca_variance`` (0.99999), ``anchors`` (``"medoid"``; ``"centroid"``).

    Returns:
        The indices and an info dict.

    Raises:
        TrajectoryArrayError: unknown sampler, bad pool, k out of range, tau <= 0, bad option.
        SamplerError: ``rids`` cannot reach k distinct-enough trajectories.
    """
    spec = sampler_spec(name)
    trajs = check_trajectories("pool", pool)
    k = check_count("k", k)
    if k > len(trajs):
        raise TrajectoryArrayError(f"k: set size {k} is larger than the pool ({len(trajs)})")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise TrajectoryArrayError(f"seed: expected an integer, got {seed!r}")
    tau = check_positive("tau", tau)
    unknown = sorted(set(params) - spec.params)
    if unknown:
        raise TrajectoryArrayError(
            f"params: sampler {name!r} does not take {unknown}; it takes {sorted(spec.params)}"
        )
    t0 = time.perf_counter()
    res = spec.function(trajs, k, int(seed), tau, params)
    info = {
        "sampler": name,
        "seed": int(seed),
        "requested_size": k,
        "size": len(res.indices),
        "pool_size": len(trajs),
        "seconds": round(time.perf_counter() - t0, 4),
        **res.info,
    }
    return SampleResult(res.indices, info, res.trajectories)
