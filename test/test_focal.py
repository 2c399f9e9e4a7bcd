from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from trajset_ros.argoverse.focal import (
    SKIP_MISSING_STEPS,
    SKIP_NON_FINITE,
    SKIP_NOT_VEHICLE,
    FocalTrack,
    check_focal,
)
from trajset_ros.argoverse.scenarios import find_scenarios, load_focal_track


def _fixture_focal(fixture_scenario_dir: Path) -> FocalTrack:
    return load_focal_track(find_scenarios(fixture_scenario_dir)[0])


def test_fixture_focal_facts(fixture_scenario_dir: Path) -> None:
    ft = _fixture_focal(fixture_scenario_dir)
    assert (ft.track_id, ft.object_type, ft.city_name) == ("138951", "vehicle", "austin")
    assert ft.scenario_id == "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
    np.testing.assert_array_equal(ft.timesteps, np.arange(110))
    np.testing.assert_allclose(ft.position_at_current, [-421.92, 1445.48], atol=0.005)
    assert abs(ft.heading_at_current - 1.4896) < 5e-4
    assert abs(ft.speed_at_current - 1.85) < 5e-3
    assert check_focal(ft) is None
    # it creeps about 2.1 m over the 6 s future (path length from t=49 to t=109)
    creep = np.linalg.norm(np.diff(ft.positions[49:], axis=0), axis=1).sum()
    assert abs(creep - 2.1) < 0.05


def test_fixture_future_in_actor_frame(fixture_scenario_dir: Path) -> None:
    ft = _fixture_focal(fixture_scenario_dir)
    fut = ft.future_local()
    assert fut.shape == (60, 2) and fut.dtype == np.float32
    # moving forward along its heading: x grows, lateral drift small
    assert 1.5 < fut[-1, 0] < 2.2 and abs(fut[-1, 1]) < 0.5
    back = ft.to_map(fut.astype(np.float64))
    assert np.abs(back - ft.positions[50:]).max() < 1e-4  # float32 rounding of ~2 m offsets
    exact = ft.to_map(ft.to_local(ft.positions[50:]))
    assert np.abs(exact - ft.positions[50:]).max() < 1e-6


def _track(positions: np.ndarray, heading: float, obj: str = "vehicle") -> FocalTrack:  # type: ignore[type-arg]
    n = len(positions)
    return FocalTrack(
        scenario_id="s",
        track_id="t",
        object_type=obj,
        city_name="c",
        timesteps=np.arange(n, dtype=np.int64),
        positions=positions,
        headings=np.full(n, heading),
        velocities=np.zeros((n, 2)),
    )


@settings(max_examples=50, deadline=None)
@given(
    x=st.floats(-5e3, 5e3),
    y=st.floats(-5e3, 5e3),
    h=st.floats(-7.0, 7.0),
    seed=st.integers(0, 2**31),
)
def test_actor_frame_round_trip(x: float, y: float, h: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    pos = np.array([x, y]) + np.cumsum(rng.normal(scale=1.0, size=(110, 2)), axis=0)
    ft = _track(pos, h)
    local = ft.to_local(pos)
    np.testing.assert_allclose(local[49], [0.0, 0.0], atol=1e-9)
    assert np.abs(ft.to_map(local) - pos).max() < 1e-6
    # the heading direction is +x in the actor frame
    ahead = ft.to_local(pos[49] + 5.0 * np.array([np.cos(h), np.sin(h)]))
    np.testing.assert_allclose(ahead, [5.0, 0.0], atol=1e-9)


def test_check_focal_reasons() -> None:
    pos = np.zeros((110, 2))
    assert check_focal(_track(pos, 0.0)) is None
    assert check_focal(_track(pos, 0.0, obj="pedestrian")) == SKIP_NOT_VEHICLE
    assert check_focal(_track(pos[:109], 0.0)) == SKIP_MISSING_STEPS
    gap = _track(pos[:110], 0.0)
    holed = FocalTrack(**{**gap.__dict__, "timesteps": np.r_[np.arange(49), np.arange(50, 111)]})
    assert check_focal(holed) == SKIP_MISSING_STEPS
    bad = pos.copy()
    bad[70, 1] = np.nan
    assert check_focal(_track(bad, 0.0)) == SKIP_NON_FINITE


def test_future_of_incomplete_track_raises() -> None:
    import pytest

    ft = _track(np.zeros((60, 2)), 0.0)
    with pytest.raises(ValueError, match="has 60 of 110 steps"):
        ft.future_local()
