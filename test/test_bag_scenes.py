"""``trajset evaluate`` on scene bags: the same scores as the AV2 files, bad bags counted, and
``--through-node`` against a live ``trajset_node``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_evaluate import write_sets

from trajset_ros.apps.bag_scenes import bag_scene_refs
from trajset_ros.argoverse.scenarios import find_scenarios
from trajset_ros.bag.scene_topics import CUSTOM_SCENARIO_ID, TOPIC_FUTURE, TOPICS
from trajset_ros.bag.writer import BagWriter
from trajset_ros.cli.main import main
from trajset_ros.evaluate.methods import METHODS
from trajset_ros.evaluate.run import EvalConfig, evaluate_scenes
from trajset_ros.evaluate.scenes import av2_scene_refs
from trajset_ros.ros.bag.convert import convert_scene, read_scene, scene_messages
from trajset_ros.sets.provenance import BuildScenes


@pytest.fixture()
def bag_and_sets(tmp_path: Path, fixture_scenario_dir: Path) -> tuple[Path, Path]:
    files = find_scenarios(fixture_scenario_dir)[0]
    bag = convert_scene(files, tmp_path / "bags")
    return bag, write_sets(tmp_path / "sets", BuildScenes.of(["other"]))


def test_bag_scores_equal_the_av2_files(
    bag_and_sets: tuple[Path, Path], fixture_scenario_dir: Path
) -> None:
    bag, sets = bag_and_sets
    cfg = EvalConfig(manifest=sets, progress=False, keep_ids=True)
    (from_bag,) = evaluate_scenes(cfg, bag_scene_refs([bag])[0]).records
    (from_av2,) = evaluate_scenes(cfg, av2_scene_refs([fixture_scenario_dir])).records
    assert from_bag.scenario_id == from_av2.scenario_id
    assert np.array_equal(from_bag.k, from_av2.k)
    np.testing.assert_allclose(from_bag.min_ade, from_av2.min_ade, atol=1e-6)
    np.testing.assert_allclose(from_bag.min_fde, from_av2.min_fde, atol=1e-6)
    assert from_bag.anchor_ids is not None and from_av2.anchor_ids is not None
    assert np.array_equal(from_bag.anchor_ids, from_av2.anchor_ids)


def test_bag_without_future_is_skipped(
    tmp_path: Path, bag_and_sets: tuple[Path, Path], fixture_scenario_dir: Path
) -> None:
    bag, sets = bag_and_sets
    scene = read_scene(find_scenarios(fixture_scenario_dir)[0])
    cut = tmp_path / "cut" / "nofuture.mcap"
    with BagWriter(cut, custom_data={CUSTOM_SCENARIO_ID: "nofuture"}) as w:
        for spec in TOPICS:
            if spec.name != TOPIC_FUTURE:
                w.add_topic(spec)
        for topic, t, data in scene_messages(scene):
            if topic != TOPIC_FUTURE:
                w.write(topic, t, data)
    (tmp_path / "cut" / "junk.mcap").write_bytes(b"junk")
    out = tmp_path / "out"
    args = [str(bag), str(tmp_path / "cut"), "--manifest", str(sets), "--out", str(out)]
    assert main(["evaluate", *args, "--no-progress"]) == 0
    doc = json.loads((out / "evaluate.json").read_text())
    assert doc["scenes"]["scored"] == 1 and doc["scenes"]["given"] == 3
    assert doc["scenes"]["skipped"] == {"bad_bag": 1, "no_future": 1}
    assert "/av2/focal_future" in doc["scenes"]["skip_examples"]["no_future"]


def test_through_node_ids_equal_in_process(
    bag_and_sets: tuple[Path, Path], tmp_path: Path, capsys: Any
) -> None:
    bag, sets = bag_and_sets
    out = tmp_path / "out"
    args = [str(bag), "--manifest", str(sets), "--out", str(out), "--through-node"]
    assert main(["evaluate", *args, "--no-progress"]) == 0
    node = json.loads((out / "evaluate.json").read_text())["through_node"]
    assert node["sent"] == node["answered"] == node["ids_equal"] == 1
    assert node["id_mismatches"] == 0 and node["differences"] == []
    served = json.loads((out / "evaluate.json").read_text())["groups"][0]
    assert served["method"] == METHODS[0]
    assert node["node_min_ade"] == pytest.approx(served["min_ade"], abs=1e-4)
