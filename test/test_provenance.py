"""The scenes a build used (scenes_used.json) and the sensor-log provenance sidecar."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from support.sets import write_builder_named_sets

from trajset_ros.argoverse.scenarios import (
    ScenarioError,
    ScenarioFiles,
    find_scenarios,
    source_log_id,
    table_scenario_ids,
    window_meta_path,
)
from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.cli.main import main as cli_main
from trajset_ros.sets.provenance import (
    OVERLAP_LOG,
    OVERLAP_SCENARIO,
    BuildScenes,
    ProvenanceError,
    load_build_scenes,
    write_build_scenes,
)

EVAL_SETS = (("intersection", "random"), ("non_intersection", "random"), ("all", "random"))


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
    from trajset_ros.argoverse.scenarios import find_scenarios
    from trajset_ros.argoverse.sensor_convert import convert_sensor_log

    convert_sensor_log(fixture_sensor_log, tmp_path, stride=50, limit=3)
    found = find_scenarios(tmp_path)
    assert found
    assert {source_log_id(f) for f in found} == {fixture_sensor_log.name}


def _renamed_copy(src: Path, root: Path, new_id: str) -> Path:
    """A build scene copied under a new folder and file name (its table keeps its own id)."""
    import shutil

    files = find_scenarios(src)[0]
    dest = root / new_id
    dest.mkdir(parents=True)
    shutil.copy(files.parquet_path, dest / f"scenario_{new_id}.parquet")
    shutil.copy(files.map_path, dest / f"log_map_archive_{new_id}.json")
    return dest


def test_a_renamed_copy_of_a_build_scene_is_in_sample_by_content(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: Any
) -> None:
    """Issue 27: a build scene under a new folder and file name was scored out_of_sample."""
    original = find_scenarios(fixture_scenario_dir)[0].scenario_id
    copy = _renamed_copy(fixture_scenario_dir, tmp_path / "data", "renamed-0000")
    assert find_scenarios(copy)[0].scenario_id == "renamed-0000"
    assert table_scenario_ids(find_scenarios(copy)[0].parquet_path) == {original}
    sets = write_builder_named_sets(
        tmp_path / "sets", EVAL_SETS, 40, "random", BuildScenes.of([original])
    )
    out = tmp_path / "out"
    args = ["--manifest", str(sets), "--out", str(out), "--no-progress"]
    assert cli_main(["evaluate", str(copy), *args]) == 2
    err = capsys.readouterr().err
    assert "1 of 1 scenes overlap the build" in err and "by scenario id 1" in err
    # The same copy converted to a bag: its custom_data holds the table's id.
    bags = tmp_path / "bags"
    assert cli_main(["bag", "from-av2", str(copy), "--out", str(bags)]) == 0
    (bag,) = bags.glob("*.mcap")
    assert bag.name == "renamed-0000.mcap"
    assert cli_main(["evaluate", str(bag), *args]) == 2
    assert "1 of 1 scenes overlap the build" in capsys.readouterr().err


def test_evaluation_records_its_settings_and_warns_when_they_differ(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: Any
) -> None:
    sets = write_builder_named_sets(
        tmp_path / "sets", EVAL_SETS, 40, "random", BuildScenes.of(["another-scene"])
    )
    manifest = sets if sets.name == "manifest.json" else sets / "manifest.json"
    doc = json.loads(manifest.read_text())
    doc["info"]["build"]["classifier"] = ClassifierSettings().to_dict()
    doc["info"]["build"]["dac_resolution_m"] = 0.1
    manifest.write_text(json.dumps(doc))
    out = tmp_path / "out"
    args = [str(fixture_scenario_dir), "--manifest", str(manifest), "--out", str(out)]
    assert cli_main(["evaluate", *args, "--no-progress"]) == 0
    assert "settings differ" not in capsys.readouterr().err
    assert (
        cli_main(
            ["evaluate", *args, "--no-progress", "--search-radius", "50", "--tag-rule", "first"]
        )
        == 0
    )
    warn = [ln for ln in capsys.readouterr().err.splitlines() if "settings differ" in ln]
    assert len(warn) == 1
    assert "classifier.search_radius_m 50.0 (build" in warn[0] and "classifier.tag_rule" in warn[0]
    settings = json.loads((out / "evaluate.json").read_text())["provenance"]["settings"]
    assert settings["classifier"]["search_radius_m"] == 50.0
    assert settings["dac"]["resolution_m"] == 0.1 and len(settings["differences"]) == 2
