"""The evaluation split of sensor-log windows: by track, seeded, displacement-selected."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from trajset_ros.argoverse.scenarios import find_scenarios, load_focal_track
from trajset_ros.argoverse.sensor_convert import convert_sensor_log
from trajset_ros.argoverse.sensor_log import SensorLog, load_sensor_log
from trajset_ros.argoverse.sensor_windows import enumerate_windows
from trajset_ros.argoverse.window_split import (
    PART_REPORTING,
    PART_TUNING,
    STRATUM_MOVING,
    STRATUM_STANDING,
    focal_displacement,
    split_tracks,
    track_strata,
)


@pytest.fixture(scope="module")
def log(fixture_sensor_log: Path) -> SensorLog:
    return load_sensor_log(fixture_sensor_log)


def test_split_is_seeded_halves_independent_of_order() -> None:
    ids = [f"track-{i}" for i in range(11)]
    a = split_tracks(ids, seed=3)
    b = split_tracks(reversed(ids + ids[:4]), seed=3)
    assert a == b
    assert len(a.tuning) == 6 and len(a.reporting) == 5
    assert not set(a.tuning) & set(a.reporting)
    assert set(a.tuning) | set(a.reporting) == set(ids)
    assert split_tracks(ids, seed=4) != a  # another seed deals other halves
    assert a.part_of(a.tuning[0]) == PART_TUNING
    assert a.part_of(a.reporting[0]) == PART_REPORTING
    with pytest.raises(KeyError):
        a.part_of("not-a-track")


def test_split_conversion_keeps_tracks_apart(
    log: SensorLog, fixture_sensor_log: Path, tmp_path: Path
) -> None:
    summary = convert_sensor_log(
        fixture_sensor_log, tmp_path, stride=20, min_displacement_m=5.0, split_seed=0
    )
    windows = enumerate_windows(log, 20)
    moving = [w for w in windows if focal_displacement(log, w) >= 5.0]
    assert 0 < len(moving) < len(windows)
    assert summary.num_selected == len(moving) == summary.num_written
    doc = json.loads((tmp_path / "split.json").read_text())
    tracks: dict[str, set[str]] = {}
    for part in (PART_TUNING, PART_REPORTING):
        files = find_scenarios(tmp_path / part)
        assert len(files) == summary.split[part] == doc["windows"][part] > 0
        tracks[part] = set()
        for f in files:
            focal = load_focal_track(f.parquet_path)
            tracks[part].add(str(focal.track_id))
            future = focal.positions[-1] - focal.positions[49]
            assert float(np.hypot(*future)) >= 5.0 - 1e-6  # the written window moves
        assert tracks[part] <= set(doc["tracks"][part])
    assert not tracks[PART_TUNING] & tracks[PART_REPORTING]


def test_stratified_split_deals_each_stratum_into_both_parts() -> None:
    moving = [f"m-{i}" for i in range(7)]
    standing = [f"s-{i}" for i in range(5)]
    strata = {t: "moving" for t in moving} | {t: "standing" for t in standing}
    split = split_tracks(moving + standing, seed=0, strata=strata)
    for group in (moving, standing):
        n_tuning = sum(t in split.tuning for t in group)
        assert n_tuning == (len(group) + 1) // 2  # each stratum halved on its own
        assert len(group) - n_tuning > 0
    # one stratum: the unstratified deal, unchanged
    assert split_tracks(moving, 0, {t: "moving" for t in moving}) == split_tracks(moving, 0)


def test_fixture_strata_hold_standing_and_moving_tracks(log: SensorLog) -> None:
    windows = enumerate_windows(log, 5)
    strata = track_strata(log, windows)
    assert set(strata) == {w.track_id for w in windows}
    assert set(strata.values()) == {STRATUM_MOVING, STRATUM_STANDING}
    split = split_tracks(strata, 0, strata)
    for part in (split.tuning, split.reporting):
        assert {strata[t] for t in part} == {STRATUM_MOVING, STRATUM_STANDING}
