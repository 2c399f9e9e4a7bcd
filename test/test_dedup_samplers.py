"""De-duplication within tau and the five samplers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.motion_profiles import generate_futures

from trajset_ros.core.validation import TrajectoryArrayError
from trajset_ros.sets import dedup, metrics, reference, registry
from trajset_ros.sets.samplers import SamplerError


@pytest.fixture(scope="module")
def pool() -> np.ndarray:
    return generate_futures(4000, seed=7)


def _pairs_reference(trajs: np.ndarray, tau: float, d: np.ndarray | None = None) -> np.ndarray:
    d = reference.pairwise_ade_reference(trajs) if d is None else d
    i, j = np.nonzero(np.triu(d < tau, k=1))
    return np.stack([i, j], axis=1)


def test_duplicate_pairs_exact(pool: np.ndarray) -> None:
    sub = pool[:500]
    d = reference.pairwise_ade_reference(sub)
    for tau in (0.05, 0.2, 0.5, 2.0):
        got = dedup.duplicate_pairs(sub, tau)
        np.testing.assert_array_equal(got, _pairs_reference(sub, tau, d))


def test_greedy_dedup_matches_reference_and_rule(pool: np.ndarray) -> None:
    sub = pool[:600].astype(np.float64)
    d = reference.pairwise_ade_reference(sub)
    for tau in (0.2, 0.5):
        kept = dedup.greedy_dedup(sub, tau).kept
        np.testing.assert_array_equal(kept, reference.greedy_dedup_reference(sub, tau))
        # No kept pair is closer than tau ...
        dk = d[np.ix_(kept, kept)]
        assert (dk[np.triu_indices(len(kept), 1)] >= tau).all()
        # ... and every removed trajectory has an earlier kept duplicate.
        removed = np.setdiff1d(np.arange(len(sub)), kept)
        for r in removed:
            ks = kept[kept < r]
            assert (d[r, ks] < tau).any()
        assert len(removed) > 0


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 60),
    st.integers(1, 10),
    st.sampled_from([0.01, 0.1, 0.3, 1.0]),
    st.integers(0, 2**31 - 1),
)
def test_dedup_property(n: int, t: int, tau: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    base = rng.normal(0, 0.3, (max(1, n // 4), t, 2))
    trajs = base[rng.integers(0, len(base), n)] + rng.normal(0, 0.05, (n, t, 2))
    order = rng.permutation(n)
    got = dedup.greedy_dedup(trajs, tau, order=order)
    np.testing.assert_array_equal(
        got.kept, reference.greedy_dedup_reference(trajs, tau, order=order)
    )
    np.testing.assert_array_equal(dedup.duplicate_pairs(trajs, tau), _pairs_reference(trajs, tau))


def test_dedup_bad_input() -> None:
    x = np.zeros((3, 60, 2))
    with pytest.raises(ValueError, match="tau"):
        dedup.greedy_dedup(x, 0.0)
    with pytest.raises(ValueError, match="tau"):
        dedup.duplicate_pairs(x, -1.0)
    with pytest.raises(ValueError, match="trajectories"):
        dedup.greedy_dedup(np.zeros((3, 60)), 0.2)
    with pytest.raises(ValueError, match="order"):
        dedup.greedy_dedup(x, 0.2, order=np.array([0, 0]))
    assert dedup.greedy_dedup(np.empty((0, 60, 2)), 0.2).kept.shape == (0,)
    assert dedup.greedy_dedup(x, 0.2).kept.tolist() == [0]


@pytest.mark.parametrize("name", registry.SAMPLERS)
def test_samplers_are_seeded_and_deterministic(name: str, pool: np.ndarray) -> None:
    params = {"num_queries": 600} if name == "metric" else {}
    if name == "covernet":
        params = {"universe_size": 2000}
    k = 100 if name == "metric" else 300
    a = registry.sample(name, pool, k, seed=1, **params)
    b = registry.sample(name, pool, k, seed=1, **params)
    c = registry.sample(name, pool, k, seed=2, **params)
    np.testing.assert_array_equal(a.indices, b.indices)
    assert not np.array_equal(np.sort(a.indices), np.sort(c.indices))
    assert len(np.unique(a.indices)) == len(a.indices)
    assert a.indices.min() >= 0 and a.indices.max() < len(pool)
    assert a.info["sampler"] == name and a.info["size"] == len(a.indices)
    if name in ("random", "rids", "metric"):
        assert len(a.indices) == k
    if name in ("random-threshold", "rids"):
        assert len(dedup.duplicate_pairs(pool[a.indices], 0.2)) == 0
    if name == "random-threshold":
        assert a.info["kept"] == len(a.indices) < 300


def test_rids_equals_recursive_definition(pool: np.ndarray) -> None:
    """RIDS computed as one greedy pass equals the literal recursive algorithm."""
    k, tau, seed = 500, 0.2, 4
    res = registry.sample("rids", pool, k, seed, tau=tau)
    perm = np.random.default_rng(seed).permutation(len(pool))
    kept = reference.greedy_dedup_reference(pool, tau, order=perm[:k]).tolist()  # Ran-Samp@tau
    first = len(kept)
    pos, rounds = k, 1
    while len(kept) < k:
        new = perm[pos : pos + k - len(kept)].tolist()  # refill from the cluster
        pos += len(new)
        kept = reference.greedy_dedup_reference(pool, tau, order=np.array(kept + new)).tolist()
        rounds += 1
    np.testing.assert_array_equal(res.indices, kept)
    assert res.info["rounds"] == rounds and res.info["after_threshold"] == first
    thr = registry.sample("random-threshold", pool, k, seed, tau=tau)
    assert thr.info["kept"] == first  # same seed, same first draw


def test_rids_impossible_pool() -> None:
    one = generate_futures(1, seed=3)
    pool = np.repeat(one, 50, axis=0) + np.random.default_rng(0).normal(0, 1e-3, (50, 60, 2))
    with pytest.raises(SamplerError, match="rids cannot reach 10"):
        registry.sample("rids", pool, 10, seed=0)
    short = registry.sample("rids", pool, 10, seed=0, allow_short=True)
    assert len(short.indices) == 1 and short.info["short"]


def _cover_reference(trajs: np.ndarray, eps: float, k: int) -> list[int]:
    d = np.stack([np.linalg.norm(trajs - x, axis=-1).max(axis=-1) for x in trajs])
    adj = d <= eps
    covered = np.zeros(len(trajs), bool)
    picked: list[int] = []
    while len(picked) < k and not covered.all():
        gain = (adj & ~covered[None, :]).sum(axis=1)
        gain[picked] = -1
        best = int(np.argmax(gain))
        picked.append(best)
        covered |= adj[best]
    return picked


def test_covernet_matches_reference_greedy_cover(pool: np.ndarray) -> None:
    sub = pool[:600].astype(np.float64)
    res = registry.sample("covernet", sub, 600, seed=0, eps=2.0, universe_size=600)
    ref = _cover_reference(sub, 2.0, 600)
    np.testing.assert_array_equal(res.indices, ref)
    assert res.info["cover_complete"]
    # Every trajectory is within eps (max pointwise) of a chosen one.
    d = np.stack([np.linalg.norm(sub[res.indices] - x, axis=-1).max(axis=-1) for x in sub])
    assert (d.min(axis=1) <= 2.0).all()


def _metric_reference(trajs: np.ndarray, k: int, seed: int, nq: int, cps: int) -> list[int]:
    """Plain-numpy greedy facility location with the sampler's random stream."""
    rng = np.random.default_rng(seed)
    n = len(trajs)
    q_idx = np.sort(rng.choice(n, size=min(n, nq), replace=False))
    cur = np.full(len(q_idx), 1e3)
    available = np.ones(n, bool)
    chosen: list[int] = []
    for _ in range(k):
        avail = np.flatnonzero(available)
        cand = avail if len(avail) <= cps else avail[np.sort(rng.choice(len(avail), cps, False))]
        d = np.stack([metrics.ade(trajs[q_idx], trajs[c]) for c in cand])
        gains = np.maximum(cur[None, :] - d, 0.0).sum(axis=1)
        best = int(cand[int(np.argmax(gains))])
        cur = np.minimum(cur, metrics.ade(trajs[q_idx], trajs[best]))
        chosen.append(best)
        available[best] = False
    return chosen


def test_metric_matches_numpy_reference(pool: np.ndarray) -> None:
    sub = pool[:700].astype(np.float64)
    res = registry.sample("metric", sub, 40, seed=5, num_queries=400, candidates_per_step=30)
    np.testing.assert_array_equal(res.indices, _metric_reference(sub, 40, 5, 400, 30))


def test_metric_beats_random(pool: np.ndarray) -> None:
    sub = pool[:2500]
    for k in (60, 200):
        m = registry.sample("metric", sub, k, seed=0, num_queries=1200)
        r = registry.sample("random", sub, k, seed=0)
        assert metrics.lb_min_ade(sub[m.indices], sub) < metrics.lb_min_ade(sub[r.indices], sub)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"name": "nope"}, "name"),
        ({"k": 0}, "k"),
        ({"k": 10_000}, "k"),
        ({"tau": 0.0}, "tau"),
        ({"tau": float("nan")}, "tau"),
        ({"seed": 1.5}, "seed"),
        ({"pool": np.empty((0, 60, 2))}, "pool"),
        ({"pool": np.full((5, 60, 2), np.nan)}, "pool"),
        ({"pool": np.zeros((5, 60))}, "pool"),
        ({"bogus": 1}, "params"),
    ],
)
def test_sampler_bad_input(kwargs: dict[str, object], name: str, pool: np.ndarray) -> None:
    args: dict[str, object] = {"name": "rids", "pool": pool[:100], "k": 10, "seed": 0}
    args.update(kwargs)
    with pytest.raises(TrajectoryArrayError, match=name):
        registry.sample(**args)  # type: ignore[arg-type]


def test_metric_sets_are_nested_with_fixed_candidates(pool: np.ndarray) -> None:
    opts = {"num_queries": 400, "candidates_per_step": 30}
    small = registry.sample("metric", pool[:1000], 25, seed=2, **opts)
    large = registry.sample("metric", pool[:1000], 50, seed=2, **opts)
    np.testing.assert_array_equal(large.indices[:25], small.indices)
