from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from trajset_ros.argoverse.focal import check_focal
from trajset_ros.argoverse.forecasting_map import forecasting_map_bytes
from trajset_ros.argoverse.reference import load_focal_track_av2, same_focal_track
from trajset_ros.argoverse.scenarios import find_scenarios, load_focal_track
from trajset_ros.argoverse.sensor_convert import write_window
from trajset_ros.argoverse.sensor_log import SensorLog, SensorLogError, load_sensor_log
from trajset_ros.argoverse.sensor_windows import Window, enumerate_windows, window_scenario


@pytest.fixture(scope="module")
def log(fixture_sensor_log: Path) -> SensorLog:
    return load_sensor_log(fixture_sensor_log)


def test_fixture_log_window_counts(log: SensorLog) -> None:
    assert (log.city_name, log.map_id, len(log.timestamps_ns)) == ("pittsburgh", 47896, 156)
    windows = enumerate_windows(log, stride=1)
    assert len(windows) == 1562
    assert len({w.track_id for w in windows}) == 40
    assert all(log.tracks[w.track_id].object_type == "vehicle" for w in windows)
    # at stride s, each run of length L >= 110 gives ceil((L - 109) / s) windows
    runs = [n for w in {w.track_id for w in windows} for _, n in log.tracks[w].runs() if n >= 110]
    for stride in (7, 10, 50):
        assert len(enumerate_windows(log, stride)) == sum(-(-(n - 109) // stride) for n in runs)
    with pytest.raises(ValueError, match="stride: must be >= 1"):
        enumerate_windows(log, 0)


def test_city_frame_matches_av2_se3(log: SensorLog, fixture_sensor_log: Path) -> None:
    import pyarrow.feather as pf
    from av2.geometry.geometry import quat_to_mat
    from av2.geometry.se3 import SE3

    ann = pf.read_table(fixture_sensor_log / "annotations.feather").to_pandas()
    poses = pf.read_table(fixture_sensor_log / "city_SE3_egovehicle.feather").to_pandas()
    poses = poses.set_index("timestamp_ns")
    for _, row in ann.sample(25, random_state=0).iterrows():
        p = poses.loc[row.timestamp_ns]
        city_se3_ego = SE3(
            rotation=quat_to_mat(p[["qw", "qx", "qy", "qz"]].to_numpy(float)),
            translation=p[["tx_m", "ty_m", "tz_m"]].to_numpy(float),
        )
        ego_se3_obj = SE3(
            rotation=quat_to_mat(row[["qw", "qx", "qy", "qz"]].to_numpy(float)),
            translation=row[["tx_m", "ty_m", "tz_m"]].to_numpy(float),
        )
        city_se3_obj = city_se3_ego.compose(ego_se3_obj)
        track = log.tracks[row.track_uuid]
        i = int(np.flatnonzero(log.timestamps_ns[track.frames] == row.timestamp_ns)[0])
        np.testing.assert_allclose(track.positions[i], city_se3_obj.translation[:2], atol=1e-9)
        r = city_se3_obj.rotation
        assert abs(np.angle(np.exp(1j * (track.headings[i] - np.arctan2(r[1, 0], r[0, 0]))))) < 1e-9


def test_motion_facts_of_the_fixture_log(log: SensorLog) -> None:
    moving = set()
    for w in enumerate_windows(log, stride=1):
        t = log.tracks[w.track_id]
        i = int(np.searchsorted(t.frames, w.start_frame))
        p = t.positions[i : i + 110]
        if np.linalg.norm(p[-1] - p[49]) >= 2.0:
            moving.add(w.track_id)
    assert len(moving) == 18  # README: 18 of the 40 move at least 2 m over a 6 s future
    errors = []  # the velocity direction follows the heading of moving vehicles
    for t in [*log.tracks.values(), log.ego]:
        fast = np.hypot(*t.velocities.T) > 3.0
        if fast.sum() > 10:
            d = np.arctan2(t.velocities[fast, 1], t.velocities[fast, 0]) - t.headings[fast]
            errors.append(np.abs(np.angle(np.exp(1j * d))))
            assert np.median(errors[-1]) < 0.2, t.track_id  # cuboid yaw lags in turns
    assert len(errors) > 20 and np.median(np.concatenate(errors)) < 0.05


def test_written_windows_load_with_av2(log: SensorLog, tmp_path: Path) -> None:
    from av2.datasets.motion_forecasting.data_schema import TrackCategory
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from av2.map.map_api import ArgoverseStaticMap

    windows = enumerate_windows(log, stride=1)
    picks = [windows[0], windows[700], windows[-1]]
    map_bytes = forecasting_map_bytes(log)
    doc = json.loads(map_bytes)
    assert all("centerline" in ln for ln in doc["lane_segments"].values())
    assert len(doc["drivable_areas"]) == 13 and len(doc["lane_segments"]) == 183
    for w in picks:
        fast = write_window(log, w, tmp_path / "fast", map_bytes)
        ref = write_window(log, w, tmp_path / "av2", map_bytes, use_av2_serializer=True)
        a = load_argoverse_scenario_parquet(fast.parquet_path)
        b = load_argoverse_scenario_parquet(ref.parquet_path)
        assert a == b  # numpy writer == av2's own serializer, through av2's loader
        assert a.scenario_id == w.scenario_id(log.log_id) == fast.scenario_id
        assert (a.focal_track_id, a.city_name, a.map_id) == (w.track_id, "pittsburgh", 47896)
        np.testing.assert_allclose(
            a.timestamps_ns,
            log.timestamps_ns[w.start_frame : w.start_frame + 110],
            rtol=0,
            atol=2e6,
        )
        by_id = {t.track_id: t for t in a.tracks}
        focal = by_id[w.track_id]
        assert focal.category == TrackCategory.FOCAL_TRACK and focal.object_type.value == "vehicle"
        assert [s.timestep for s in focal.object_states] == list(range(110))
        assert [s.observed for s in focal.object_states] == [t < 50 for t in range(110)]
        assert len(by_id["AV"].object_states) == 110
        assert sum(t.category == TrackCategory.FOCAL_TRACK for t in a.tracks) == 1
        ArgoverseStaticMap.from_json(fast.map_path)
        ft = load_focal_track(fast)
        assert same_focal_track(ft, load_focal_track_av2(fast)) and check_focal(ft) is None
        src = log.tracks[w.track_id]
        i = int(np.searchsorted(src.frames, w.start_frame))
        np.testing.assert_array_equal(ft.positions, src.positions[i : i + 110])
    assert len(find_scenarios(tmp_path / "fast")) == 3


def test_scenario_ids_are_deterministic(log: SensorLog) -> None:
    w = enumerate_windows(log, stride=1)
    ids = {x.scenario_id(log.log_id) for x in w}
    assert len(ids) == len(w)
    assert Window(w[5].track_id, w[5].start_frame).scenario_id(log.log_id) == w[5].scenario_id(
        log.log_id
    )
    assert window_scenario(log, w[5]).scenario_id == w[5].scenario_id(log.log_id)
    with pytest.raises(ValueError, match="does not cover frames"):
        window_scenario(log, Window(w[0].track_id, 150))


def _copy_log(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_bad_logs_name_file_and_field(fixture_sensor_log: Path, tmp_path: Path) -> None:
    import pyarrow.feather as pf

    d = _copy_log(fixture_sensor_log, tmp_path / "nomap")
    shutil.rmtree(d / "map")
    (d / "map").mkdir()
    with pytest.raises(SensorLogError, match=r"expected one log_map_archive_\*.json, found 0"):
        load_sensor_log(d)

    d = _copy_log(fixture_sensor_log, tmp_path / "nocol")
    t = pf.read_table(d / "annotations.feather").drop_columns(["qz"])
    pf.write_feather(t, d / "annotations.feather")
    with pytest.raises(SensorLogError, match=r"annotations.feather: missing column 'qz'"):
        load_sensor_log(d)

    d = _copy_log(fixture_sensor_log, tmp_path / "nopose")
    poses = pf.read_table(d / "city_SE3_egovehicle.feather").to_pandas()
    ann = pf.read_table(d / "annotations.feather").to_pandas()
    poses = poses[poses.timestamp_ns != ann.timestamp_ns.iloc[0]]
    pf.write_feather(poses, d / "city_SE3_egovehicle.feather")
    with pytest.raises(SensorLogError, match=r"city_SE3_egovehicle.feather: no ego pose at"):
        load_sensor_log(d)

    d = _copy_log(fixture_sensor_log, tmp_path / "nan")
    ann.loc[3, "tx_m"] = np.nan
    pf.write_feather(ann, d / "annotations.feather")
    with pytest.raises(SensorLogError, match=r"annotations.feather: column 'tx_m' has NaN"):
        load_sensor_log(d)

    d = _copy_log(fixture_sensor_log, tmp_path / "corrupt")
    raw = (d / "annotations.feather").read_bytes()
    (d / "annotations.feather").write_bytes(raw[: len(raw) // 3])
    with pytest.raises(SensorLogError, match=r"annotations.feather: unreadable feather"):
        load_sensor_log(d)


def test_map_crop_keeps_what_is_near_the_window(log: SensorLog, tmp_path: Path) -> None:
    import shapely
    from av2.map.map_api import ArgoverseStaticMap

    from trajset_ros.argoverse.forecasting_map import ForecastingMap
    from trajset_ros.argoverse.sensor_windows import window_region
    from trajset_ros.argoverse.vector_map import VectorMap

    fmap = ForecastingMap.from_log(log)
    full = VectorMap.from_file(log.map_path)
    w = enumerate_windows(log, stride=1)[300]
    files = write_window(log, w, tmp_path, map_radius_m=30.0, forecasting_map=fmap)
    assert files.map_path.stat().st_mode & 0o777 == 0o644
    ArgoverseStaticMap.from_json(files.map_path)
    crop = VectorMap.from_file(files.map_path)
    path = shapely.LineString(window_region(log, w))
    near = {i for i, ln in full.lanes.items() if shapely.Polygon(ln.polygon).distance(path) <= 30.0}
    assert set(crop.lanes) == near and 0 < len(near) < len(full.lanes)
    for lane_id in near:
        np.testing.assert_array_equal(
            crop.lanes[lane_id].centerline, full.lanes[lane_id].centerline
        )
    assert 0 < len(crop.drivable_areas) <= len(full.drivable_areas)
    assert crop.dangling_successors()  # a crop leaves successors outside it, as AV2 maps do
    with pytest.raises(ValueError, match="map_radius_m: must be > 0"):
        from trajset_ros.argoverse.sensor_convert import convert_sensor_log

        convert_sensor_log(log.log_dir, tmp_path / "x", map_radius_m=0.0)
