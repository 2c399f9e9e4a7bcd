from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from trajset_ros.av2.vector_map import MapFormatError, VectorMap


def test_fixture_map_facts(fixture_map_path: Path) -> None:
    m = VectorMap.from_file(fixture_map_path)
    assert m.map_id == "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
    assert len(m.lanes) == 71
    assert sum(ln.is_intersection for ln in m.lanes.values()) == 32
    assert sum(ln.lane_type == "VEHICLE" for ln in m.lanes.values()) == 34
    assert sum(ln.lane_type == "BIKE" for ln in m.lanes.values()) == 37
    assert len(m.drivable_areas) == 2
    n_succ = sum(len(ln.successors) for ln in m.lanes.values())
    assert (n_succ, len(m.dangling_successors())) == (87, 8)


def test_matches_av2_static_map(fixture_map_path: Path) -> None:
    from av2.map.map_api import ArgoverseStaticMap

    ref = ArgoverseStaticMap.from_json(fixture_map_path)
    m = VectorMap.from_file(fixture_map_path)
    ref_json = json.loads(fixture_map_path.read_text())
    assert set(ref.vector_lane_segments) == set(m.lanes)
    for lane_id, seg in ref.vector_lane_segments.items():
        ours = m.lanes[lane_id]
        assert seg.is_intersection == ours.is_intersection
        assert seg.lane_type.value == ours.lane_type
        assert list(seg.successors) == list(ours.successors)
        raw = ref_json["lane_segments"][str(lane_id)]["centerline"]
        np.testing.assert_allclose([(p["x"], p["y"]) for p in raw], ours.centerline)
        np.testing.assert_allclose(seg.polygon_boundary[:, :2], ours.polygon)


def test_sensor_map_centerlines_derived_like_av2(fixture_sensor_log: Path) -> None:
    from av2.map.map_api import ArgoverseStaticMap

    path = next((fixture_sensor_log / "map").glob("log_map_archive_*.json"))
    m = VectorMap.from_file(path)
    assert m.map_id == "7fab2350-7eaf-3b7e-a39d-6937a4c1bede"
    ref = ArgoverseStaticMap.from_json(path)
    for lane_id in list(m.lanes)[:20]:
        np.testing.assert_allclose(
            ref.get_lane_segment_centerline(lane_id)[:, :2], m.lanes[lane_id].centerline
        )


def test_json_round_trip_through_av2(fixture_map_path: Path, tmp_path: Path) -> None:
    from av2.map.map_api import ArgoverseStaticMap

    m = VectorMap.from_file(fixture_map_path)
    out = tmp_path / "log_map_archive_roundtrip.json"
    out.write_text(json.dumps(m.to_json_dict()))
    again = VectorMap.from_file(out)
    assert set(again.lanes) == set(m.lanes)
    ArgoverseStaticMap.from_json(out)  # av2's own loader reads what we write


def _doc(fixture_map_path: Path) -> dict:  # type: ignore[type-arg]
    return json.loads(fixture_map_path.read_text())  # type: ignore[no-any-return]


def test_malformed_json_names_the_source() -> None:
    with pytest.raises(MapFormatError, match="topic /map: malformed JSON"):
        VectorMap.from_json(b"{not json", source="topic /map")


def test_missing_key_names_the_field(fixture_map_path: Path) -> None:
    doc = _doc(fixture_map_path)
    lane_id = next(iter(doc["lane_segments"]))
    del doc["lane_segments"][lane_id]["successors"]
    with pytest.raises(
        MapFormatError, match=rf"lane_segments\[{lane_id}\]: missing key 'successors'"
    ):
        VectorMap.from_dict(doc, source="m.json")
    with pytest.raises(MapFormatError, match="missing key 'drivable_areas'"):
        VectorMap.from_dict({"lane_segments": {}}, source="m.json")


def test_nan_coordinate_names_the_point(fixture_map_path: Path) -> None:
    doc = _doc(fixture_map_path)
    lane_id = next(iter(doc["lane_segments"]))
    doc["lane_segments"][lane_id]["centerline"][2]["y"] = float("nan")
    with pytest.raises(MapFormatError, match=rf"lane_segments\[{lane_id}\].centerline\[2\]: NaN"):
        VectorMap.from_dict(doc, source="m.json")
