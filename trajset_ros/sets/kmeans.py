"""The ``kmeans`` sampler: the MultiPath / MTR anchor peer, k-means++ on the flattened futures.

Not one of the paper's samplers: the anchors most forecasting stacks use (MultiPath's anchors,
MTR's intention points) are k-means centroids of training futures. Route (docs/sets.md):

1. the pool ``(N, 60, 2)`` flattened to ``(N, 120)`` (metres, float64), projected on its
   principal components (PCA, centred) keeping the fewest that explain at least
   ``pca_variance`` of the variance (the futures are smooth: about 20 of 120 at 0.99999);
2. k-means++ seeding (scikit-learn ``kmeans_plusplus``, greedy, seeded) on a seeded subsample
   of ``init_sample`` pool members (the whole pool when it is smaller), in float32 (the
   projected futures, metres: 1e-5 m resolution; float32 is several times faster here);
3. Lloyd iterations on *all* N projected futures (scikit-learn ``KMeans``, ``algorithm="lloyd"``,
   ``n_init=1``, at most ``max_iter`` iterations, relative tolerance ``tol``), in float32;
4. the ADE-medoid of each cluster: the member nearest (ADE, av2's ``compute_ade``) to its
   centroid mapped back to 60 x 2 (ties: lowest pool index); an empty cluster takes the
   nearest not-yet-taken pool member. So every anchor is a real future, as the paper's sets
   (the default, ``anchors="medoid"``); ``anchors="centroid"`` serves the centroids themselves
   (MultiPath's anchors), the medoids then naming each one's nearest pool member.

Same pool, k, seed and parameters give the same indices (scikit-learn's Lloyd with a fixed
thread count; see docs/sets.md for the caveat across BLAS builds).
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64, NDArrayInt
from trajset_ros.core.validation import TrajectoryArrayError, check_count
from trajset_ros.sets.samplers import SampleResult

DEFAULT_KMEANS_ITERATIONS: Final[int] = 25
DEFAULT_KMEANS_TOL: Final[float] = 1.0e-4
DEFAULT_KMEANS_INIT_SAMPLE: Final[int] = 20_000
DEFAULT_PCA_VARIANCE: Final[float] = 0.99999
ANCHOR_MEDOID: Final[str] = "medoid"
ANCHOR_CENTROID: Final[str] = "centroid"
KMEANS_PARAMS: Final[frozenset[str]] = frozenset(
    {"max_iter", "tol", "init_sample", "pca_variance", "anchors"}
)


def _pca(flat: NDArrayFloat64, variance: float) -> tuple[NDArrayFloat64, NDArrayFloat64, float]:
    """(N, d) scores, (d, 120) components and the explained share of the leading d components.

    The components are the eigenvectors of the (120, 120) covariance (``numpy.linalg.eigh``,
    largest first; each sign fixed so its largest-magnitude entry is positive: deterministic).
    """
    centred = flat - flat.mean(axis=0)
    cov = centred.T @ centred
    vals, vecs = np.linalg.eigh(cov)
    vals, vecs = vals[::-1].clip(min=0.0), vecs[:, ::-1]
    total = float(vals.sum())
    if total <= 0.0:  # every future equal: one component suffices
        d = 1
        share = 1.0
    else:
        cum = np.cumsum(vals) / total
        d = min(len(vals), int(np.searchsorted(cum, variance)) + 1)
        share = float(cum[d - 1])
    comps = vecs[:, :d].T
    flip = np.sign(comps[np.arange(d), np.abs(comps).argmax(axis=1)])
    comps = comps * np.where(flip == 0, 1.0, flip)[:, None]
    return centred @ comps.T, comps, share


def _medoids(
    trajs: NDArrayFloat64, centroids: NDArrayFloat64, labels: NDArrayInt
) -> tuple[NDArrayInt, int]:
    """Per cluster, the member of lowest ADE to the centroid (lowest index on ties).

    Returns:
        (k,) pool indices in cluster order, and the count of empty clusters that took the
        nearest free pool member instead.
    """
    k = len(centroids)
    d = np.linalg.norm(trajs - centroids[labels], axis=2).mean(axis=1)  # ADE to own centroid
    order = np.lexsort((np.arange(len(trajs)), d, labels))  # by label, then ADE, then index
    first = np.ones(len(order), dtype=bool)
    first[1:] = labels[order[1:]] != labels[order[:-1]]
    out = np.full(k, -1, dtype=np.int64)
    out[labels[order[first]]] = order[first]
    empty = np.flatnonzero(out < 0)
    if len(empty):
        taken = np.zeros(len(trajs), dtype=bool)
        taken[out[out >= 0]] = True
        for c in empty.tolist():
            dc = np.linalg.norm(trajs - centroids[c], axis=2).mean(axis=1)
            dc[taken] = np.inf
            out[c] = int(np.argmin(dc))
            taken[out[c]] = True
    return out, len(empty)


def sample_kmeans(
    trajs: NDArrayFloat64, k: int, seed: int, tau: float, params: dict[str, Any]
) -> SampleResult:
    """k-means++ anchors as ADE-medoids (module docstring); ``tau`` does not apply.

    Args:
        trajs: (N, 60, 2) float64 checked pool.
        k: set size (1 <= k <= N).
        seed: seed of the subsample, the k-means++ seeding and Lloyd's empty-cluster handling.
        tau: unused (the registry passes it to every sampler).
        params: ``max_iter`` (25), ``tol`` (1e-4), ``init_sample`` (20000), ``pca_variance``
            (0.99999), ``anchors`` (``"medoid"``; ``"centroid"``).

    Returns:
        ``SampleResult``: (k,) medoid indices in cluster order, the run's facts and, for
        ``anchors="centroid"``, the (k, 60, 2) centroids.
    """
    import sklearn
    from sklearn.cluster import KMeans, kmeans_plusplus

    del tau
    max_iter = check_count("max_iter", params.get("max_iter", DEFAULT_KMEANS_ITERATIONS))
    tol = float(params.get("tol", DEFAULT_KMEANS_TOL))
    if not np.isfinite(tol) or tol < 0.0:
        raise TrajectoryArrayError(f"tol: a tolerance >= 0, got {tol}")
    init_sample = check_count("init_sample", params.get("init_sample", DEFAULT_KMEANS_INIT_SAMPLE))
    variance = float(params.get("pca_variance", DEFAULT_PCA_VARIANCE))
    if not 0.0 < variance <= 1.0:
        raise TrajectoryArrayError(f"pca_variance: must lie in (0, 1], got {variance}")
    anchors = params.get("anchors", ANCHOR_MEDOID)
    if anchors not in (ANCHOR_MEDOID, ANCHOR_CENTROID):
        raise TrajectoryArrayError(
            f"anchors: {anchors!r}; expected {ANCHOR_MEDOID!r} or {ANCHOR_CENTROID!r}"
        )
    n = len(trajs)
    rng = np.random.default_rng(seed)
    scores64, comps, share = _pca(trajs.reshape(n, -1), variance)
    scores = np.ascontiguousarray(scores64, dtype=np.float32)
    m = min(n, max(init_sample, k))
    sub = np.sort(rng.choice(n, size=m, replace=False)) if m < n else np.arange(n)
    sk_seed = int(rng.integers(2**31 - 1))
    init, _ = kmeans_plusplus(scores[sub], n_clusters=k, random_state=sk_seed)
    km = KMeans(
        n_clusters=k,
        init=init,
        n_init=1,
        max_iter=max_iter,
        tol=tol,
        algorithm="lloyd",
        random_state=sk_seed,
        copy_x=False,
    ).fit(scores)
    mean = trajs.reshape(n, -1).mean(axis=0)
    centers = np.asarray(km.cluster_centers_, dtype=np.float64)
    centroids = (centers @ comps + mean).reshape(k, *trajs.shape[1:])
    labels = np.asarray(km.labels_, dtype=np.int64)
    indices, empty = _medoids(trajs, centroids, labels)
    info = {
        "init": "k-means++ (scikit-learn kmeans_plusplus, greedy)",
        "init_sample": int(m),
        "max_iter": max_iter,
        "tol": tol,
        "iterations": int(km.n_iter_),
        "converged": bool(km.n_iter_ < max_iter),
        "inertia_pca_m2": float(km.inertia_),
        "pca_variance": variance,
        "pca_dims": int(comps.shape[0]),
        "pca_explained": share,
        "dtype": "float32",
        "anchors": "ade_medoid" if anchors == ANCHOR_MEDOID else "centroid",
        "empty_clusters": int(empty),
        "library": f"scikit-learn {sklearn.__version__}",
    }
    return SampleResult(indices, info, centroids if anchors == ANCHOR_CENTROID else None)
