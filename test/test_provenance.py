"""The scenes a build used (scenes_used.json) and the sensor-log provenance sidecar."""

from __future__ import annotations

from pathlib import Path

import pytest

from trajset_ros.av2.scenarios import ScenarioError, ScenarioFiles, source_log_id, window_meta_path
from trajset_ros.sets.provenance import (
    OVERLAP_LOG,
    OVERLAP_SCENARIO,
    BuildScenes,
    ProvenanceError,
    load_build_scenes,
    write_build_scenes,
)


def test_round_trip_and_overlap(tmp_path: Path) -> None:
    scenes = BuildScenes.of(["b", "a"], ["log1", None])
    entry = write_build_scenes(tmp_path, scenes)
    assert entry["scenarios"] == 2 and entry["logs"] == 1
    got = load_build_scenes(tmp_path, entry)
    assert got == scenes
    assert got.overlap("a", None) == OVERLAP_SCENARIO
    assert got.overlap("z", "log1") == OVERLAP_LOG
    assert got.overlap("z", "log2") is None
    assert got.overlap("z", None) is None


def test_damaged_or_missing_scene_list_is_refused(tmp_path: Path) -> None:
    entry = write_build_scenes(tmp_path, BuildScenes.of(["a"]))
    with pytest.raises(ProvenanceError, match="does not record"):
        load_build_scenes(tmp_path, None)
    with pytest.raises(ProvenanceError, match="plain file name"):
        load_build_scenes(tmp_path, {**entry, "file": "../x.json"})
    (tmp_path / entry["file"]).write_text('{"format_version": 1}')
    with pytest.raises(ProvenanceError, match="sha256"):
        load_build_scenes(tmp_path, entry)
    (tmp_path / entry["file"]).unlink()
    with pytest.raises(ProvenanceError, match="cannot read"):
        load_build_scenes(tmp_path, entry)


def test_source_log_id_from_sidecar(tmp_path: Path) -> None:
    files = ScenarioFiles("s1", tmp_path / "scenario_s1.parquet", tmp_path / "m.json")
    assert source_log_id(files) is None
    window_meta_path(files).write_text('{"log_id": "abc"}')
    assert source_log_id(files) == "abc"
    window_meta_path(files).write_text('{"log_id": 3}')
    with pytest.raises(ScenarioError, match="log_id"):
        source_log_id(files)


def test_sensor_log_windows_name_their_log(fixture_sensor_log: Path, tmp_path: Path) -> None:
    from trajset_ros.av2.scenarios import find_scenarios
    from trajset_ros.av2.sensor_convert import convert_sensor_log

    convert_sensor_log(fixture_sensor_log, tmp_path, stride=50, limit=3)
    found = find_scenarios(tmp_path)
    assert found
    assert {source_log_id(f) for f in found} == {fixture_sensor_log.name}
