from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from trajset_ros.argoverse.vector_map import MapFormatError, VectorMap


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


# Hostile maps (issue 16 item 9): each refused with MapFormatError naming the lane and field.


def _first_lane(doc: dict) -> tuple[str, dict]:  # type: ignore[type-arg]
    key = next(iter(doc["lane_segments"]))
    return key, doc["lane_segments"][key]


def test_repeated_lane_key_is_refused(fixture_map_path: Path) -> None:
    text = fixture_map_path.read_text()
    key, lane = _first_lane(json.loads(text))
    dup = json.dumps(lane)
    marker = '"lane_segments": {'
    assert marker in text
    bad = text.replace(marker, f'{marker}"{key}": {dup}, ', 1)
    with pytest.raises(MapFormatError, match=rf"key '{key}' appears twice"):
        VectorMap.from_json(bad, source="m.json")


def test_key_that_disagrees_with_the_lane_id_is_refused(fixture_map_path: Path) -> None:
    doc = _doc(fixture_map_path)
    _, lane = _first_lane(doc)
    doc["lane_segments"]["999"] = dict(lane)  # a second key for the same lane id
    with pytest.raises(MapFormatError, match=r"lane_segments\[999\]\.id: .* disagrees"):
        VectorMap.from_dict(doc, source="m.json")


@pytest.mark.parametrize("bad_id", [1.5, True, "7", 2**70])
def test_non_integer_lane_id_is_refused(fixture_map_path: Path, bad_id: object) -> None:
    doc = _doc(fixture_map_path)
    key, lane = _first_lane(doc)
    lane["id"] = bad_id
    with pytest.raises(MapFormatError, match=rf"lane_segments\[{key}\]\.id: expected an integer"):
        VectorMap.from_dict(doc, source="m.json")


def test_non_integer_successor_is_refused(fixture_map_path: Path) -> None:
    doc = _doc(fixture_map_path)
    key, lane = _first_lane(doc)
    lane["successors"] = [1.7]
    with pytest.raises(MapFormatError, match=rf"\[{key}\]\.successors\[0\]: expected an integer"):
        VectorMap.from_dict(doc, source="m.json")


@pytest.mark.parametrize("value", ["12.5", True, None, [1.0]])
def test_non_number_coordinate_is_refused(fixture_map_path: Path, value: object) -> None:
    doc = _doc(fixture_map_path)
    key, lane = _first_lane(doc)
    lane["centerline"][1]["x"] = value
    with pytest.raises(MapFormatError, match=rf"\[{key}\]\.centerline\[1\]\.x: expected a number"):
        VectorMap.from_dict(doc, source="m.json")


def test_string_coordinate_in_a_sensor_map_is_refused(fixture_sensor_log: Path) -> None:
    path = next((fixture_sensor_log / "map").glob("log_map_archive_*.json"))
    doc = json.loads(path.read_text())
    key, lane = _first_lane(doc)
    lane["left_lane_boundary"][0]["z"] = "0"
    with pytest.raises(MapFormatError, match=rf"\[{key}\]\.left_lane_boundary\[0\]\.z: expected"):
        VectorMap.from_dict(doc, source="m.json")


@pytest.mark.parametrize("value", [1e308, -1e308, 2e7, 10**400])
def test_far_point_is_refused(fixture_map_path: Path, value: float) -> None:
    doc = _doc(fixture_map_path)
    key, lane = _first_lane(doc)
    lane["right_lane_boundary"][0]["y"] = value
    text = json.dumps(doc)
    with pytest.raises(MapFormatError, match=rf"\[{key}\]\.right_lane_boundary\[0\]: out-of-range"):
        VectorMap.from_json(text, source="m.json")


def test_zero_area_drivable_polygon_is_refused(fixture_map_path: Path) -> None:
    doc = _doc(fixture_map_path)
    key = next(iter(doc["drivable_areas"]))
    doc["drivable_areas"][key]["area_boundary"] = [
        {"x": 1.0, "y": 1.0, "z": 0.0},
        {"x": 2.0, "y": 2.0, "z": 0.0},
        {"x": 3.0, "y": 3.0, "z": 0.0},
    ]
    with pytest.raises(MapFormatError, match=rf"drivable_areas\[{key}\]\.area_boundary: .* m\^2"):
        VectorMap.from_dict(doc, source="m.json")


def _nested(depth: int) -> bytes:
    return b"[" * depth + b"]" * depth


@pytest.mark.parametrize(
    "data",
    [
        b'{"lane_segments": {"1": {"id": 1, "is_intersection": false, "lane_type": ["V"], '
        b'"left_lane_boundary": [], "right_lane_boundary": [], "successors": []}}, '
        b'"drivable_areas": {}}',
        b'{"lane_segments": {}, "drivable_areas": {"0": {"area_boundary": '
        b'[{"x": 1e999, "y": 0}, {"x": 0, "y": 1}, {"x": 1, "y": 1}]}}}',
        b'{"lane_segments": {}, "drivable_areas": {"0": {"area_boundary": '
        b'[{"x": 123456789012345678901234567890, "y": 0}, {"x": 0, "y": 1}, {"x": 1, "y": 1}]}}}',
        b'{"lane_segments": {"1": {"id": 1, "is_intersection": false, "lane_type": "VEHICLE", '
        b'"left_lane_boundary": [["x"]], "right_lane_boundary": [3], "successors": []}}, '
        b'"drivable_areas": {}}',
        b'{"lane_segments": {"1": {"id": 1, "is_intersection": false, "lane_type": "VEHICLE", '
        b'"left_lane_boundary": [{"x": 0, "y": 0}], "right_lane_boundary": [{"x": 0, "y": 1}], '
        b'"successors": [], "left_lane_mark_type": {"a": 1}}}, "drivable_areas": {}}',
        _nested(100_000),
        b"\xff\xfe{",
        "\ud800".encode("utf-8", "surrogatepass"),
    ],
)
def test_hostile_documents_raise_only_map_format_error(data: bytes) -> None:
    with pytest.raises(MapFormatError):
        VectorMap.from_json(data, source="hostile")


def test_surrogate_text_raises_map_format_error() -> None:
    with pytest.raises(MapFormatError, match="not UTF-8"):
        VectorMap.from_json("\ud800", source="hostile")
