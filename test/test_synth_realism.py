"""Synthetic focal futures look like real ones: standing vehicles, speed bins, queues, map size."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

SPEED_EDGES = (0.0, 1.0, 5.0, 10.0, 15.0, np.inf)


@pytest.fixture(scope="module")
def scenes() -> list[Any]:
    """200 generated (not written) scenes."""
    from trajset_ros.synth import generate_scene

    return [generate_scene(11, i) for i in range(200)]


def _speeds(sc: Any) -> np.ndarray:
    return np.asarray(np.linalg.norm(sc.focal.states.velocities, axis=1))


def test_every_speed_bin_has_futures_and_half_stand(scenes: list[Any]) -> None:
    v49 = np.array([_speeds(sc)[49] for sc in scenes])
    counts, _ = np.histogram(v49, bins=np.asarray(SPEED_EDGES))
    assert (counts >= 2).all(), counts  # 0-1, 1-5, 5-10, 10-15, >15 m/s
    assert 0.4 <= counts[0] / len(scenes) <= 0.7  # the fixture log: 54-62 % at rest
    for lo, hi in ((1.0, 5.0), (5.0, 10.0), (10.0, 15.0)):  # both scene types where realistic
        sel = [sc for sc, v in zip(scenes, v49, strict=True) if lo <= v < hi]
        assert {sc.meta["enters_intersection"] for sc in sel} == {True, False}, (lo, hi)


def test_queues_stops_and_starts_at_junctions(scenes: list[Any]) -> None:
    queued = starts = 0
    for sc in scenes:
        m, v = sc.meta, _speeds(sc)
        d = m["path_distance_to_junction_m"]
        if v[49] < 0.1 and d is not None and 0.0 < d <= 30.0:
            queued += 1  # at rest before the junction (stop line or behind other cars)
        if v[49] < 0.1 and v[109] > 3.0:
            starts += 1  # the queue is released during the future
        if m["maneuver"] == "stationary":  # never creeps: only the box-centre drift moves it
            p = sc.focal.states.positions
            assert np.linalg.norm(p - p[0], axis=1).max() < 1.2, sc.scenario_id
            assert m["stopped_steps"] == 110
    assert queued >= 10 and starts >= 4, (queued, starts)


def test_maps_span_an_av2_forecasting_map(scenes: list[Any]) -> None:
    """About 100 m x 200 m like the fixture map (99 m x 195 m), also around a standing car."""
    ext, standing = [], []
    for sc in scenes:
        pts = np.vstack([ln.centerline for ln in sc.vector_map.lanes.values()])
        ext.append(np.sort(pts.max(axis=0) - pts.min(axis=0)))
        standing.append(sc.meta["maneuver"] == "stationary")
        p49 = sc.focal.states.positions[49]
        assert np.linalg.norm(pts - p49, axis=1).max() >= 40.0  # the crop reaches 45 m out
    e = np.asarray(ext)
    short, long = np.median(e, axis=0)
    assert 80.0 <= short <= 140.0 and 140.0 <= long <= 260.0, (short, long)
    assert np.median(e[np.asarray(standing), 1]) >= 100.0


def test_focal_features_of_known_tracks() -> None:
    from trajset_ros.synth.realism import FEATURES, focal_features, moving

    t = np.arange(110) * 0.1
    # straight at 10 m/s along +y, heading pi/2
    pos = np.stack([np.zeros(110), 10.0 * t], axis=1)
    vel = np.tile([0.0, 10.0], (110, 1))
    f = focal_features(pos, np.full(110, np.pi / 2), vel)
    assert f.shape == (len(FEATURES) + 1,)
    np.testing.assert_allclose(f, [10.0, 60.0, 0.0, 0.0, 60.0], atol=1e-9)
    # a quarter circle to the left (radius 20 m) over the future: lateral +20, heading +pi/2
    ang = np.clip((t - 4.9) / 6.0, 0.0, 1.0) * np.pi / 2
    pos = np.stack([20.0 * np.sin(ang), 20.0 - 20.0 * np.cos(ang)], axis=1)
    f = focal_features(pos, ang, np.tile([5.0, 0.0], (110, 1)))
    assert f[2] == pytest.approx(np.pi / 2)
    assert f[3] == pytest.approx(20.0)
    assert f[1] == pytest.approx(10.0 * np.pi, rel=1e-3)
    rows = np.array([[0, 0, 0, 0, 4.9], [0, 0, 0, 0, 5.0]], dtype=np.float64)
    assert len(moving(rows)) == 1
    with pytest.raises(ValueError, match="110 steps"):
        focal_features(pos[:50], ang[:50], vel[:50])
