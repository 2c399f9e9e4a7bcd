"""Synthetic AV2 scenarios: av2 loaders read them, determinism, ground truth, realism bounds."""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.cli.main import main as cli_main
from trajset_ros.synth import MANEUVERS as MANEUVERS_ALL
from trajset_ros.synth import generate_dataset

SEED = 7
N_SCENES = 48


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synth")
    generate_dataset(root, N_SCENES, SEED, workers=1)
    return root


def _scenes(root: Path) -> list[Path]:
    return sorted(p for p in root.iterdir() if p.is_dir())


def _meta(d: Path) -> dict[str, Any]:
    meta: dict[str, Any] = json.loads((d / f"synth_meta_{d.name}.json").read_text())
    return meta


def test_layout_and_av2_loaders_read_every_file(dataset: Path) -> None:
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from av2.map.map_api import ArgoverseStaticMap

    dirs = _scenes(dataset)
    assert len(dirs) == N_SCENES
    for d in dirs:
        sid = d.name
        scenario = load_argoverse_scenario_parquet(d / f"scenario_{sid}.parquet")
        assert scenario.scenario_id == sid
        assert len(scenario.timestamps_ns) == 110
        focal = [t for t in scenario.tracks if t.track_id == scenario.focal_track_id]
        assert len(focal) == 1 and focal[0].category.value == 3
        assert focal[0].object_type.value == "vehicle"
        assert [s.timestep for s in focal[0].object_states] == list(range(110))
        assert [s.observed for s in focal[0].object_states] == [t < 50 for t in range(110)]
        assert any(t.track_id == "AV" for t in scenario.tracks)
        assert 4 <= len(scenario.tracks) <= 8
        static_map = ArgoverseStaticMap.from_json(d / f"log_map_archive_{sid}.json")
        ours = VectorMap.from_file(d / f"log_map_archive_{sid}.json")
        assert set(static_map.vector_lane_segments) == set(ours.lanes)
        assert len(static_map.vector_drivable_areas) >= 1
        assert _meta(d)["scenario_id"] == sid


def test_same_seed_gives_identical_bytes(tmp_path: Path) -> None:
    generate_dataset(tmp_path / "a", 6, 123, workers=1)
    generate_dataset(tmp_path / "b", 6, 123, workers=2)
    generate_dataset(tmp_path / "c", 6, 124, workers=1)
    da, db, dc = _digest(tmp_path / "a"), _digest(tmp_path / "b"), _digest(tmp_path / "c")
    assert da == db
    assert set(da).isdisjoint(dc)  # other seed: other scenario ids


def test_enters_intersection_matches_independent_shapely(dataset: Path) -> None:
    """The sidecar's ground truth against av2's own objects and per-point shapely tests."""
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from av2.map.map_api import ArgoverseStaticMap

    truth = Counter()
    for d in _scenes(dataset):
        sid = d.name
        scenario = load_argoverse_scenario_parquet(d / f"scenario_{sid}.parquet")
        focal = next(t for t in scenario.tracks if t.track_id == scenario.focal_track_id)
        future = [s.position for s in focal.object_states if s.timestep >= 50]
        static_map = ArgoverseStaticMap.from_json(d / f"log_map_archive_{sid}.json")
        polys = [  # the vehicle's lane types (SPEC 3: nodes usable by the actor)
            shapely.Polygon(ls.polygon_boundary[:, :2]).buffer(0)
            for ls in static_map.vector_lane_segments.values()
            if ls.is_intersection and ls.lane_type.value in ("VEHICLE", "BUS")
        ]
        path = shapely.LineString(future)
        expected = any(p.intersects(path) for p in polys)
        meta = _meta(d)
        assert meta["enters_intersection"] is expected, sid
        truth[expected] += 1
    assert truth[True] >= 5 and truth[False] >= 5


def test_cli_writes_scenes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["synth", str(tmp_path / "o"), "--scenes", "3", "--seed", "1"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["scenes"] == 3
    assert len(_scenes(tmp_path / "o")) == 3
    assert cli_main(["synth", str(tmp_path / "o"), "--scenes", "-1"]) == 2


@pytest.fixture(scope="module")
def scenes() -> list[Any]:
    """200 generated (not written) scenes of another seed, for distribution checks."""
    from trajset_ros.synth import generate_scene

    return [generate_scene(11, i) for i in range(200)]


def test_fast_writer_writes_the_bytes_of_av2s_serializer(tmp_path: Path) -> None:
    from trajset_ros.synth import generate_scene, write_scene

    for i in range(5):
        scene = generate_scene(3, i)
        a = write_scene(scene, tmp_path / "av2", writer="av2")
        b = write_scene(scene, tmp_path / "fast", writer="fast")
        assert a.parquet_path.read_bytes() == b.parquet_path.read_bytes()
        assert a.map_path.read_bytes() == b.map_path.read_bytes()
    with pytest.raises(ValueError, match="writer"):
        write_scene(generate_scene(3, 0), tmp_path, writer="csv")


def test_maps_are_valid_av2_local_maps(dataset: Path) -> None:
    dangling = total = 0
    kinds: Counter[str] = Counter()
    for d in _scenes(dataset):
        m = VectorMap.from_file(d / f"log_map_archive_{d.name}.json")
        meta = _meta(d)
        kinds[meta["map_kind"]] += 1
        assert m.drivable_areas
        lanes = m.lanes
        assert {ln.lane_type for ln in lanes.values()} <= {"VEHICLE", "BIKE"}
        for ln in lanes.values():
            for s in ln.successors:  # links are symmetric where both ends are in the crop
                if s in lanes:
                    assert ln.id in lanes[s].predecessors
            for nb in (ln.left_neighbor_id, ln.right_neighbor_id):
                assert nb is None or nb in lanes
            length = float(np.linalg.norm(np.diff(ln.centerline, axis=0), axis=1).sum())
            if ln.is_intersection:
                assert 4.0 <= length <= 60.0
                assert not ln.left_neighbor_id and not ln.right_neighbor_id
            else:
                assert 10.0 <= length <= 70.0, (d.name, ln.id, length)  # outer lane of a bend
            # centerline between its boundaries
            poly = shapely.Polygon(ln.polygon)
            mid = ln.centerline[len(ln.centerline) // 2]
            assert poly.buffer(0.05).contains(shapely.Point(mid))
        n_dangling = len(m.dangling_successors())
        dangling += n_dangling
        total += sum(len(ln.successors) for ln in lanes.values())
        assert n_dangling >= 1  # every crop cuts some lane
        assert meta["num_dangling_successors"] == n_dangling
        assert meta["junction_in_map"] == any(ln.is_intersection for ln in lanes.values())
        if meta["map_kind"] in ("straight_road", "curved_road"):
            assert not meta["junction_in_map"]
    assert 0.03 <= dangling / total <= 0.4  # partly dangling, like real crops (8 of 87)
    assert set(kinds) == {"four_way", "t_junction", "straight_road", "curved_road"}


def test_junction_maps_have_turn_connectors_and_bike_lanes(scenes: list[Any]) -> None:
    turns: Counter[str] = Counter()
    with_bike = with_neighbours = 0
    for sc in scenes:
        lanes = sc.vector_map.lanes
        with_bike += any(ln.lane_type == "BIKE" for ln in lanes.values())
        with_neighbours += any(ln.left_neighbor_id is not None for ln in lanes.values())
        for ln in lanes.values():
            if not (ln.is_intersection and ln.lane_type == "VEHICLE"):
                continue
            d = np.diff(ln.centerline, axis=0)
            h = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
            delta = np.degrees(h[-1] - h[0])
            turns["left" if delta > 45 else "right" if delta < -45 else "straight"] += 1
            # a connector joins lanes of the map or dangles into the crop edge
            assert len(ln.successors) == 1 and len(ln.predecessors) == 1
    assert min(turns.values()) >= 20, turns
    assert with_bike >= 50 and with_neighbours >= 100


def test_drivable_area_covers_the_focal_track(scenes: list[Any]) -> None:
    covered = []
    for sc in scenes:
        area = shapely.union_all([shapely.Polygon(a) for a in sc.vector_map.drivable_areas])
        xy = sc.focal.states.positions
        covered.append(bool(shapely.contains_xy(area, xy[:, 0], xy[:, 1]).all()))
    assert np.mean(covered) >= 0.95


def test_focal_kinematics_are_bounded_and_smooth(scenes: list[Any]) -> None:
    for sc in scenes:
        st = sc.focal.states
        assert len(st.timesteps) == 110
        speed = np.linalg.norm(st.velocities, axis=1)
        assert speed.max() <= 25.5
        # speed from positions over 1 s windows
        disp = np.linalg.norm(st.positions[10:] - st.positions[:-10], axis=1)
        assert disp.max() <= 25.5
        # acceleration from the velocity column over 0.5 s windows: bounded
        acc = np.linalg.norm(st.velocities[5:] - st.velocities[:-5], axis=1) / 0.5
        assert acc.max() <= 5.5, (sc.scenario_id, acc.max())
        # second difference of positions over 1 s: smooth (no jumps)
        p = st.positions
        acc_pos = np.linalg.norm(p[20:] - 2 * p[10:-10] + p[:-20], axis=1) / 1.0
        assert acc_pos.max() <= 5.5
        # heading consistent with the direction of motion while moving
        moving = speed > 2.0
        motion = np.arctan2(st.velocities[:, 1], st.velocities[:, 0])
        err = np.abs((st.headings - motion + np.pi) % (2 * np.pi) - np.pi)
        assert (err[moving] < 0.12).all(), (sc.scenario_id, err[moving].max())


def test_maneuver_mix_and_labels(scenes: list[Any]) -> None:
    from trajset_ros.synth import MANEUVERS

    mix = Counter(sc.meta["maneuver"] for sc in scenes)
    assert set(mix) == set(MANEUVERS)
    assert all(mix[m] >= 1 for m in MANEUVERS), mix  # turns are rare, as on the fixture log
    placements = Counter(sc.meta["placement"] for sc in scenes)
    assert set(placements) == {"approach", "inside", "departed", "far", "no_junction"}
    enters = np.mean([sc.meta["enters_intersection"] for sc in scenes])
    assert 0.1 <= enters <= 0.5
    far_with_junction = [
        sc for sc in scenes if sc.meta["junction_in_map"] and not sc.meta["enters_intersection"]
    ]
    assert len(far_with_junction) >= 10  # junction in the map, not reached by the future
    for sc in scenes:
        m, st = sc.meta, sc.focal.states
        turn = np.degrees(np.unwrap(st.headings)[-1] - np.unwrap(st.headings)[0])
        if m["maneuver"] == "left_turn":
            assert turn > 30.0, (sc.scenario_id, turn)
        if m["maneuver"] == "right_turn":
            assert turn < -30.0, (sc.scenario_id, turn)
        speed = np.linalg.norm(st.velocities, axis=1)
        if m["maneuver"] == "stop_and_go":
            assert m["stopped_steps"] > 0
            assert speed.min() < 0.5 and speed.max() > 2.0  # standstill and moving
        if m["maneuver"] == "lane_change":  # never through a junction while changing
            assert m["placement"] != "inside" and speed.max() >= 6.0
        if m["placement"] == "inside":
            assert m["path_distance_to_junction_m"] <= 0.0


def test_sidecar_fields_agree_with_the_scene(scenes: list[Any]) -> None:
    from trajset_ros.classify.ground_truth import intersection_steps

    for sc in scenes:
        m = sc.meta
        inside = intersection_steps(sc.vector_map, sc.focal.states.positions[50:])
        assert m["enters_intersection"] == bool(inside.any())
        if m["enters_intersection"]:
            assert m["junction_in_map"]
            assert 50 <= m["first_intersection_step"] <= 109
            assert inside[m["first_intersection_step"] - 50]
        else:
            assert m["first_intersection_step"] is None
        assert m["speed_at_current_mps"] <= 25.0
        assert m["num_tracks"] == len(sc.tracks)
        types = {t.object_type for t in sc.tracks}
        assert types <= {"vehicle", "bus", "motorcyclist", "pedestrian", "cyclist"}
        assert sc.tracks[1].track_id == "AV" and len(sc.tracks[1].states.timesteps) == 110
        assert 2 <= len(sc.tracks) - 2 <= 6
        for t in sc.tracks[2:]:
            assert len(t.states.timesteps) >= 10
            assert t.category in (0, 1, 2)
            if t.category == 2:
                assert len(t.states.timesteps) == 110


def test_size_per_scenario(dataset: Path) -> None:
    sizes = []
    for d in _scenes(dataset):
        sizes.append(sum(p.stat().st_size for p in d.iterdir() if not p.name.startswith("synth_")))
    assert np.mean(sizes) <= 70_000, np.mean(sizes)  # AV2-sized map crops (about 100 m x 180 m)
    assert np.max(sizes) <= 150_000


def test_focal_starts_on_an_aligned_vehicle_lane(scenes: list[Any]) -> None:
    """SPEC 3 candidates exist for most scenes: a VEHICLE centerline within 5 m, within 10 deg."""
    found = []
    for sc in scenes:
        st = sc.focal.states
        p, h = st.positions[49], st.headings[49]
        ok = False
        for ln in sc.vector_map.vehicle_lanes().values():
            c = ln.centerline
            seg = np.diff(c, axis=0)
            mids = 0.5 * (c[1:] + c[:-1])
            near = np.linalg.norm(mids - p, axis=1) <= 5.0 + 0.5 * np.linalg.norm(seg, axis=1)
            dirs = seg / np.linalg.norm(seg, axis=1, keepdims=True)
            aligned = dirs @ np.array([np.cos(h), np.sin(h)]) >= np.cos(np.radians(10.0))
            ok = ok or bool((near & aligned).any())
        found.append(ok)
    assert np.mean(found) >= 0.95


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**40), index=st.integers(0, 10**6))
def test_any_seed_and_index_give_a_valid_deterministic_scene(seed: int, index: int) -> None:
    import uuid

    import orjson

    from trajset_ros.synth import generate_scene, scenario_uuid

    a, b = generate_scene(seed, index), generate_scene(seed, index)
    assert a.meta == b.meta
    assert a.scenario_id == scenario_uuid(seed, index)
    assert uuid.UUID(a.scenario_id).version == 4
    for ta, tb in zip(a.tracks, b.tracks, strict=True):
        np.testing.assert_array_equal(ta.states.positions, tb.states.positions)
        assert np.isfinite(ta.states.positions).all() and np.isfinite(ta.states.headings).all()
    doc = orjson.loads(orjson.dumps(a.vector_map.to_json_dict()))
    parsed = VectorMap.from_dict(doc, source="hypothesis")
    assert set(parsed.lanes) == set(a.vector_map.lanes) and parsed.vehicle_lanes()
    focal = a.focal.states
    assert len(focal.timesteps) == 110
    assert np.linalg.norm(focal.velocities, axis=1).max() <= 25.5
    assert a.meta["maneuver"] in MANEUVERS_ALL


def test_sidecar_truth_equals_the_project_ground_truth_on_written_files(dataset: Path) -> None:
    """The data layer's fast reader + the classifier's ground truth agree with the sidecar."""
    from trajset_ros.argoverse.scenarios import find_scenarios, load_focal_track, load_map
    from trajset_ros.classify.ground_truth import future_enters_intersection

    files = find_scenarios(dataset)
    assert len(files) == N_SCENES  # the sidecar does not match the scenario glob
    for f in files:
        track = load_focal_track(f)
        truth = future_enters_intersection(load_map(f), track.positions[50:])
        assert _meta(dataset / f.scenario_id)["enters_intersection"] is truth, f.scenario_id
