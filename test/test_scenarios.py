from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.av2_scenes import write_scenario

from trajset_ros.argoverse.focal import (
    SKIP_BAD_MAP,
    SKIP_BAD_SCENARIO,
    SKIP_MISSING_MAP,
    SKIP_MISSING_STEPS,
    SKIP_NOT_VEHICLE,
)
from trajset_ros.argoverse.reference import load_focal_track_av2, same_focal_track
from trajset_ros.argoverse.scan import summarize
from trajset_ros.argoverse.scenarios import (
    TRACK_COLUMNS,
    ScenarioError,
    find_scenarios,
    load_focal_track,
    load_map,
    read_scenario_columns,
    scenario_timestamps_ns,
)
from trajset_ros.argoverse.vector_map import MapFormatError, VectorMap


def test_find_scenarios_on_fixture(av2_root: Path, fixture_map_path: Path) -> None:
    found = find_scenarios(av2_root)
    assert [f.scenario_id for f in found] == ["0a1e6f0a-1817-4a98-b02e-db8c9327d151"]
    assert found[0].map_path == fixture_map_path and found[0].has_map
    assert find_scenarios(found[0].parquet_path) == found


def test_find_scenarios_empty_path_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"no AV2 scenarios found \(expected \*\*/scenario_"):
        find_scenarios(tmp_path)
    with pytest.raises(ScenarioError, match="no such file or directory"):
        find_scenarios(tmp_path / "nope")


def test_fast_and_av2_paths_agree_on_fixture(fixture_scenario_dir: Path) -> None:
    files = find_scenarios(fixture_scenario_dir)[0]
    fast, ref = load_focal_track(files), load_focal_track_av2(files)
    assert same_focal_track(fast, ref)
    assert len(fast.timesteps) == 110


def test_read_scenario_columns_matches_av2_tracks(fixture_scenario_dir: Path) -> None:
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )

    path = find_scenarios(fixture_scenario_dir)[0].parquet_path
    cols = read_scenario_columns(path)
    ref = load_argoverse_scenario_parquet(path)
    assert len(set(cols["track_id"])) == len(ref.tracks) == 58
    np.testing.assert_array_equal(scenario_timestamps_ns(cols), ref.timestamps_ns)
    for track in ref.tracks[::7]:
        rows = cols["track_id"] == track.track_id
        np.testing.assert_array_equal(
            cols["position_x"][rows], [s.position[0] for s in track.object_states]
        )
        assert set(cols["object_type"][rows]) == {track.object_type.value}
    assert set(TRACK_COLUMNS) <= set(cols)


def test_fast_and_av2_paths_agree_on_written_scenes(tmp_path: Path) -> None:
    for seed, (obj, steps) in enumerate(
        [("vehicle", range(110)), ("bus", range(110)), ("vehicle", range(3, 110))]
    ):
        path = write_scenario(tmp_path / f"s{seed}", f"scene-{seed}", seed, obj, steps)
        fast, ref = load_focal_track(path), load_focal_track_av2(path)
        assert same_focal_track(fast, ref), seed
        assert fast.object_type == obj and len(fast.timesteps) == len(steps)


def _assert_same_lanes(map_path: Path) -> None:
    from av2.map.map_api import ArgoverseStaticMap

    ref = ArgoverseStaticMap.from_json(map_path)
    ours = VectorMap.from_file(map_path)
    doc = json.loads(map_path.read_text())
    assert set(ref.vector_lane_segments) == set(ours.lanes)
    for lane_id, seg in ref.vector_lane_segments.items():
        ln = ours.lanes[lane_id]
        assert (seg.is_intersection, seg.lane_type.value) == (ln.is_intersection, ln.lane_type)
        assert list(seg.successors) == list(ln.successors)
        assert list(seg.predecessors) == list(ln.predecessors)
        assert (seg.left_neighbor_id, seg.right_neighbor_id) == (
            ln.left_neighbor_id,
            ln.right_neighbor_id,
        )
        np.testing.assert_array_equal(seg.left_lane_boundary.xyz[:, :2], ln.left_boundary)
        np.testing.assert_array_equal(seg.right_lane_boundary.xyz[:, :2], ln.right_boundary)
        # av2 always derives centerlines from the boundaries; forecasting maps store them
        raw = doc["lane_segments"][str(lane_id)].get("centerline")
        if raw is None:
            np.testing.assert_allclose(
                ref.get_lane_segment_centerline(lane_id)[:, :2], ln.centerline, atol=1e-9
            )
        else:
            np.testing.assert_array_equal([(p["x"], p["y"]) for p in raw], ln.centerline)
        np.testing.assert_array_equal(seg.polygon_boundary[:, :2], ln.polygon)
    ref_areas = sorted(ref.vector_drivable_areas.values(), key=lambda a: a.xyz[0, 0])
    our_areas = sorted(ours.drivable_areas, key=lambda a: a[0, 0])
    assert len(ref_areas) == len(our_areas)
    for ra, oa in zip(ref_areas, our_areas, strict=True):
        ref_xy = ra.xyz[:, :2]
        if len(ref_xy) == len(oa) + 1:  # av2 closes the polygon
            np.testing.assert_array_equal(ref_xy[-1], ref_xy[0])
            ref_xy = ref_xy[:-1]
        np.testing.assert_array_equal(ref_xy, oa)


def test_vector_map_matches_av2_on_fixture_and_written_maps(
    fixture_map_path: Path, fixture_sensor_log: Path, tmp_path: Path
) -> None:
    _assert_same_lanes(fixture_map_path)
    _assert_same_lanes(next((fixture_sensor_log / "map").glob("log_map_archive_*.json")))
    for seed in range(3):
        write_scenario(tmp_path / f"s{seed}", f"m{seed}", seed)
        _assert_same_lanes(tmp_path / f"s{seed}" / f"log_map_archive_m{seed}.json")


def test_corrupt_parquet_names_the_file(fixture_scenario_dir: Path, tmp_path: Path) -> None:
    src = find_scenarios(fixture_scenario_dir)[0].parquet_path
    bad = tmp_path / "scenario_bad.parquet"
    bad.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    with pytest.raises(ScenarioError, match=r"scenario_bad.parquet: unreadable parquet"):
        load_focal_track(bad)
    with pytest.raises(ScenarioError, match=r"scenario_bad.parquet: av2 cannot load"):
        load_focal_track_av2(bad)


def test_missing_column_names_the_field(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    path = write_scenario(tmp_path / "s", "nocol", 0)
    table = pq.read_table(path).drop_columns(["heading"])
    pq.write_table(table, path)
    with pytest.raises(ScenarioError, match=r"scenario_nocol.parquet: missing column 'heading'"):
        load_focal_track(path)


def test_missing_map_is_a_clear_error(tmp_path: Path) -> None:
    write_scenario(tmp_path / "s", "nomap", 0, with_map=False)
    files = find_scenarios(tmp_path)[0]
    assert not files.has_map
    with pytest.raises(
        ScenarioError, match=r"no map file beside it \(expected log_map_archive_nomap"
    ):
        load_map(files)


def test_scan_skips_counts_and_goes_on(fixture_scenario_dir: Path, tmp_path: Path) -> None:
    import shutil

    shutil.copytree(fixture_scenario_dir, tmp_path / "good")
    write_scenario(tmp_path / "ped", "ped", 1, focal_type="pedestrian")
    write_scenario(tmp_path / "short", "short", 2, focal_steps=range(20, 110))
    write_scenario(tmp_path / "nomap", "nomap", 3, with_map=False)
    corrupt = write_scenario(tmp_path / "corrupt", "corrupt", 4)
    corrupt.write_bytes(corrupt.read_bytes()[:100])
    write_scenario(tmp_path / "nan", "nan", 5)
    doc = json.loads((tmp_path / "nan" / "log_map_archive_nan.json").read_text())
    doc["lane_segments"]["10"]["centerline"][1]["x"] = float("nan")
    (tmp_path / "nan" / "log_map_archive_nan.json").write_text(json.dumps(doc))
    write_scenario(tmp_path / "nokey", "nokey", 6)
    doc = json.loads((tmp_path / "nokey" / "log_map_archive_nokey.json").read_text())
    del doc["lane_segments"]["11"]["lane_type"]
    (tmp_path / "nokey" / "log_map_archive_nokey.json").write_text(json.dumps(doc))

    s = summarize(tmp_path)
    par = summarize(tmp_path, workers=2, chunk_size=2)  # the same counts from a process pool
    assert par.to_dict() == s.to_dict()
    assert s.num_scenarios == 7 and s.num_kept == 1
    assert s.skip_reasons == {
        SKIP_NOT_VEHICLE: 1,
        SKIP_MISSING_STEPS: 1,
        SKIP_MISSING_MAP: 1,
        SKIP_BAD_SCENARIO: 1,
        SKIP_BAD_MAP: 2,
    }
    assert s.focal_types == {"vehicle": 5, "pedestrian": 1}
    assert "scenario_corrupt.parquet" in s.examples[SKIP_BAD_SCENARIO]
    with pytest.raises(MapFormatError, match=r"lane_segments\[10\].centerline\[1\]: NaN"):
        VectorMap.from_file(tmp_path / "nan" / "log_map_archive_nan.json")
    with pytest.raises(
        MapFormatError, match=r"log_map_archive_nokey.json: .*missing key 'lane_type'"
    ):
        load_map(find_scenarios(tmp_path / "nokey")[0])


def test_fast_and_av2_paths_agree_on_synthetic_scenes(tmp_path: Path) -> None:
    from trajset_ros.synth import generate_dataset

    generate_dataset(tmp_path, 6, seed=3, workers=1)
    found = find_scenarios(tmp_path)
    assert len(found) == 6
    for files in found:
        assert same_focal_track(load_focal_track(files), load_focal_track_av2(files)), (
            files.scenario_id
        )
        _assert_same_lanes(files.map_path)
    assert summarize(tmp_path).num_scenarios == 6


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    steps=st.sets(st.integers(0, 109), min_size=1, max_size=110),
    obj=st.sampled_from(["vehicle", "bus", "pedestrian", "cyclist", "unknown"]),
    seed=st.integers(0, 2**16),
)
def test_fast_and_av2_paths_agree_property(
    tmp_path: Path, steps: set[int], obj: str, seed: int
) -> None:
    from trajset_ros.argoverse.focal import check_focal

    path = write_scenario(
        tmp_path / f"p{seed}", f"p{seed}", seed, obj, sorted(steps), num_others=2, with_map=False
    )
    fast, ref = load_focal_track(path), load_focal_track_av2(path)
    assert same_focal_track(fast, ref)
    np.testing.assert_array_equal(fast.timesteps, sorted(steps))
    reason = check_focal(fast)
    assert (reason is None) == (obj == "vehicle" and len(steps) == 110)


def test_focal_id_without_rows_is_counted(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from trajset_ros.argoverse.focal import SKIP_NO_FOCAL
    from trajset_ros.argoverse.scenarios import NoFocalTrackError

    path = write_scenario(tmp_path / "s", "ghost", 0)
    table = pq.read_table(path)
    idx = table.column_names.index("focal_track_id")
    table = table.set_column(idx, "focal_track_id", pa.array(["ghost"] * table.num_rows))
    pq.write_table(table, path)
    with pytest.raises(NoFocalTrackError, match=r"scenario_ghost.parquet: focal_track_id 'ghost'"):
        load_focal_track(path)
    s = summarize(tmp_path)
    assert s.skip_reasons == {SKIP_NO_FOCAL: 1} and s.num_kept == 0


def test_scan_policy_checks_the_track_before_the_map(tmp_path: Path) -> None:
    from trajset_ros.argoverse.scan import read_scenario

    write_scenario(tmp_path / "ped", "ped", 1, focal_type="pedestrian", with_map=False)
    write_scenario(tmp_path / "ok", "ok", 2)
    write_scenario(tmp_path / "nomap", "nomap", 3, with_map=False)
    ped = read_scenario(find_scenarios(tmp_path / "ped")[0])
    assert ped.skip_reason == SKIP_NOT_VEHICLE and ped.focal is not None and ped.error is None
    nomap = read_scenario(find_scenarios(tmp_path / "nomap")[0], load_vector_map=False)
    assert nomap.skip_reason == SKIP_MISSING_MAP and "log_map_archive_nomap" in str(nomap.error)

    ok = find_scenarios(tmp_path / "ok")[0]
    lazy = read_scenario(ok, load_vector_map=False)  # the caller loads the map itself
    assert lazy.kept and lazy.vector_map is None and lazy.focal is not None
    assert lazy.focal.track_id == "focal-1"
    seen: list[Path] = []

    def loader(path: Path) -> VectorMap:
        seen.append(path)
        return VectorMap.from_file(path)

    full = read_scenario(ok, map_loader=loader)
    assert full.kept and full.vector_map is not None and seen == [ok.map_path]

    def bad_loader(path: Path) -> VectorMap:
        raise MapFormatError(f"{path}: broken")

    bad = read_scenario(ok, map_loader=bad_loader)
    assert bad.skip_reason == SKIP_BAD_MAP and bad.focal is not None and "broken" in str(bad.error)
