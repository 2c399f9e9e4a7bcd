"""ADE/FDE as av2, exact nearest-set search, LB.minADE / LB.minFDE / miss rate."""

from __future__ import annotations

import numpy as np
import pytest
from av2.datasets.motion_forecasting.eval import metrics as av2_metrics
from hypothesis import given, settings
from hypothesis import strategies as st
from support.motion_profiles import generate_futures

from trajset_ros.core.validation import TrajectoryArrayError
from trajset_ros.sets import metrics, nearest, reference


def test_ade_fde_match_av2() -> None:
    rng = np.random.default_rng(0)
    for dtype in (np.float32, np.float64):
        fc = rng.normal(0, 5, (6, 60, 2)).astype(dtype)
        gt = rng.normal(0, 5, (60, 2)).astype(dtype)
        np.testing.assert_allclose(metrics.ade(fc, gt), av2_metrics.compute_ade(fc, gt), rtol=1e-6)
        np.testing.assert_allclose(metrics.fde(fc, gt), av2_metrics.compute_fde(fc, gt), rtol=1e-6)
    assert metrics.ade(gt, gt) == pytest.approx(0.0)


def _check_nearest(tset: np.ndarray, queries: np.ndarray) -> None:
    ref = reference.nearest_ade_reference(tset, queries)
    fast = nearest.nearest_ade(tset, queries)
    brute = reference.nearest_ade_bruteforce(tset, queries)
    np.testing.assert_allclose(fast.distance, ref.distance, atol=1e-5, rtol=0)
    np.testing.assert_allclose(brute.distance, ref.distance, atol=1e-9, rtol=0)
    # The index must be a true minimizer: its ADE equals the minimum.
    got = metrics.ade(tset[fast.index], queries)
    np.testing.assert_allclose(got, ref.distance, atol=1e-9, rtol=0)
    # Where the minimum is unique (clear gap), the index equals np.argmin's.
    d = np.stack([metrics.ade(tset, q) for q in queries])
    srt = np.sort(d, axis=1)
    clear = srt[:, 1] - srt[:, 0] > 1e-9 if d.shape[1] > 1 else np.ones(len(d), bool)
    np.testing.assert_array_equal(fast.index[clear], ref.index[clear])


def test_nearest_matches_reference_on_vehicle_futures() -> None:
    pool = generate_futures(1000, seed=11).astype(np.float64)
    _check_nearest(pool[:250], pool[250:])


def test_nearest_with_duplicates_and_ties() -> None:
    base = generate_futures(50, seed=3).astype(np.float64)
    tset = np.concatenate([base, base[:20], base[5:10]])  # exact ties: lowest index wins
    queries = np.concatenate([base, base + 0.05])
    res = nearest.nearest_ade(tset, queries)
    ref = reference.nearest_ade_reference(tset, queries)
    np.testing.assert_array_equal(res.index, ref.index)
    np.testing.assert_allclose(res.distance, ref.distance, atol=1e-12)


traj_arrays = st.integers(min_value=1, max_value=12).flatmap(
    lambda t: st.tuples(
        st.integers(1, 25), st.integers(1, 25), st.just(t), st.integers(0, 2**31 - 1)
    )
)


@settings(max_examples=30, deadline=None)
@given(traj_arrays, st.sampled_from([0.1, 1.0, 10.0]))
def test_nearest_property(shape: tuple[int, int, int, int], scale: float) -> None:
    k, q, t, seed = shape
    rng = np.random.default_rng(seed)
    # Clustered data with random walks: many near-ties and overlapping mean points.
    centers = rng.normal(0, scale, (3, 1, 2))
    tset = centers[rng.integers(0, 3, k)] + np.cumsum(rng.normal(0, scale / 5, (k, t, 2)), 1)
    qs = centers[rng.integers(0, 3, q)] + np.cumsum(rng.normal(0, scale / 5, (q, t, 2)), 1)
    if seed % 3 == 0:
        tset = np.round(tset, 1)  # coarse grid: exact ties
        qs = np.round(qs, 1)
    _check_nearest(tset, qs)


def test_nearest_fde_is_exact() -> None:
    pool = generate_futures(1500, seed=5).astype(np.float64)
    res = nearest.nearest_fde(pool[:300], pool[300:])
    ref = np.stack([metrics.fde(pool[:300], q) for q in pool[300:]]).min(axis=1)
    np.testing.assert_allclose(res.distance, ref, atol=1e-9)


def test_set_metrics_match_reference() -> None:
    pool = generate_futures(1200, seed=21)
    tset, queries = pool[:200], pool[200:]
    got = metrics.set_metrics(tset, queries)
    ref = reference.set_metrics_reference(tset, queries)
    assert got.lb_min_ade == pytest.approx(ref.lb_min_ade, abs=1e-9)
    assert got.lb_min_fde == pytest.approx(ref.lb_min_fde, abs=1e-9)
    assert got.miss_rate == pytest.approx(ref.miss_rate)
    assert 0.0 < got.miss_rate < 1.0
    assert metrics.lb_min_ade(tset, queries) == pytest.approx(ref.lb_min_ade, abs=1e-9)
    assert got.to_dict()["set_size"] == 200
    # the report's noise rule: the SE of LB.minADE over the queries
    min_ade, _ = metrics.query_minima(tset, queries)
    assert got.lb_min_ade_se == pytest.approx(np.std(min_ade, ddof=1) / np.sqrt(len(queries)))
    assert 0.0 < got.lb_min_ade_se < got.lb_min_ade
    # The set evaluated on itself: every query finds itself.
    assert metrics.lb_min_ade(tset, tset) == 0.0


def test_subset_of_query_minima_is_the_subset_metrics() -> None:
    """The builder scores a T_full set on each cluster by subsetting one search's minima."""
    pool = generate_futures(900, seed=5)
    tset, queries = pool[:150], pool[150:]
    min_ade, min_fde = metrics.query_minima(tset, queries)
    rows = np.flatnonzero(np.arange(len(queries)) % 3 == 1)
    whole = metrics.SetMetrics.from_minima(min_ade[rows], min_fde[rows], len(tset))
    assert whole == metrics.set_metrics(tset, queries[rows])  # bit for bit


def test_empty_queries_give_empty_result() -> None:
    tset = generate_futures(5, seed=1)
    res = nearest.nearest_ade(tset, np.empty((0, 60, 2)))
    assert res.index.shape == (0,)


@pytest.mark.parametrize(
    ("tset", "queries", "name"),
    [
        (np.empty((0, 60, 2)), np.zeros((3, 60, 2)), "trajectory_set"),
        (np.zeros((3, 60, 2)), np.empty((0, 60, 2)), "queries"),
        (np.zeros((3, 60)), np.zeros((3, 60, 2)), "trajectory_set"),
        (np.zeros((3, 60, 2)), np.zeros((3, 50, 2)), "queries"),
        (np.zeros((3, 60, 3)), np.zeros((3, 60, 2)), "trajectory_set"),
        (np.full((3, 60, 2), np.nan), np.zeros((3, 60, 2)), "trajectory_set"),
        (np.zeros((3, 60, 2)), np.array([[["a", "b"]] * 60]), "queries"),
    ],
)
def test_bad_input_names_the_argument(tset: np.ndarray, queries: np.ndarray, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        metrics.set_metrics(tset, queries)


def test_nan_query_is_refused_with_its_index() -> None:
    q = np.zeros((4, 60, 2))
    q[2, 7, 1] = np.nan
    with pytest.raises(TrajectoryArrayError, match=r"queries: NaN .* trajectory 2"):
        metrics.lb_min_ade(np.zeros((2, 60, 2)), q)
