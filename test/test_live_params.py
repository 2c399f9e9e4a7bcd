"""Live parameters of trajset_node: validated, refused with a reason, applied between answers."""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import RosHarness
from rclpy.parameter import Parameter
from support.fixture_map import FOCAL_XY, FOCAL_YAW
from support.sets import write_fixture_sets
from test_node_selection import start_node

from trajset_ros.ros.client import NodeClient
from trajset_ros.ros.node import TrajsetNode
from trajset_ros.ros.topics import OUTPUT_ANCHOR_SET, OUTPUT_SCENE, OUTPUT_SELECTION
from trajset_ros.serve.settings import DEFAULT_DAC_MARGIN_M
from trajset_ros.sets.artifacts import load_manifest

SPEED = 1.85


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_fixture_sets(tmp_path_factory.mktemp("live_sets"))


def _start(
    ros: RosHarness, manifest: Path, map_path: Path, outputs: tuple[str, ...], **params: Any
) -> tuple[TrajsetNode, NodeClient]:
    node, client = start_node(ros, manifest, outputs, **params)
    client.send_map(map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 20.0)
    return node, client


def _set(node: TrajsetNode, **values: Any) -> Any:
    return node.set_parameters_atomically([Parameter(k, value=v) for k, v in values.items()])


def test_bad_values_are_refused_with_a_reason_and_change_nothing(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, _ = _start(ros, manifest, fixture_map_path, (OUTPUT_SELECTION,))
    before = node.settings
    cases = {
        "classifier.tag_rule": "bogus",  # refused by ClassifierSettings
        "output_frame": "base_link",  # refused by ServiceSettings
        "dac.margin_m": 50.0,  # out of the descriptor's range
        "manifest_path": "/nonexistent/manifest.json",  # refused before loading
        "kernel_threads": 1,  # read-only
    }
    for name, value in cases.items():
        result = _set(node, **{name: value})
        assert not result.successful and result.reason, name
        assert node.get_parameter(name).value != value
    assert "tag_rule" in _set(node, **{"classifier.tag_rule": "bogus"}).reason
    assert "nonexistent" in _set(node, manifest_path="/nonexistent/manifest.json").reason
    assert node.settings == before and node.service.settings == before.service


def test_classifier_output_and_marker_values_apply_to_the_next_answer(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest, fixture_map_path, (OUTPUT_ANCHOR_SET, OUTPUT_SCENE))
    assert _set(node, output_frame="actor", **{"markers.max_anchors": 3}).successful
    assert node.service.settings.output_frame == "actor" and node.outputs.max_marker_anchors == 3
    client.send_track("t1", 1, *FOCAL_XY, FOCAL_YAW, vx=SPEED)
    client.wait_scenes(1)
    aset = client.got[OUTPUT_ANCHOR_SET][-1]
    assert aset.header.frame_id == "t1/actor"
    served = {s.name: s for s in load_manifest(manifest).load_served().values()}
    local = served[aset.set_name].trajectories[np.asarray(aset.anchor_ids)]
    assert local.tobytes() == aset.xy.tobytes()


def test_a_map_shaping_value_rebuilds_the_map_and_comes_in_with_it(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest, fixture_map_path, (OUTPUT_SCENE,))
    old = node.service.map_state
    assert old is not None and old.dac_margin_m == DEFAULT_DAC_MARGIN_M > 0.0
    assert _set(node, **{"dac.margin_m": 0.0, "dac.min_kept": 0}).successful
    assert node.service.settings.dac_min_kept == 0  # not map-shaping: at once
    assert ros.wait_for(lambda: node.service.map_state is not old, 20.0)
    state = node.service.map_state
    assert state is not None and state.dac_margin_m == 0.0
    assert node.service.settings.dac_margin_m == 0.0
    client.send_track("t", 2, *FOCAL_XY, FOCAL_YAW, vx=SPEED)
    (scene,) = client.wait_scenes(1)
    assert scene["valid"] and scene["dac_mode"] == "strict"


def test_a_live_manifest_swap_under_10_hz_never_mixes_two_builds(
    ros: RosHarness, manifest: Path, tmp_path: Path, fixture_map_path: Path
) -> None:
    other = write_fixture_sets(tmp_path / "other", 600, seed=31, label="other")
    builds = {}
    for path in (manifest, other):
        for s in load_manifest(path).load_served().values():
            builds[s.name] = (path, s.trajectories)
    node, client = _start(
        ros, manifest, fixture_map_path, (OUTPUT_ANCHOR_SET, OUTPUT_SELECTION, OUTPUT_SCENE)
    )
    stop = threading.Event()
    sent: list[int] = []

    def stream() -> None:  # 10 Hz, two tracks
        stamp = 1
        while not stop.is_set():
            for track in ("a", "b"):
                client.send_track(track, stamp, *FOCAL_XY, FOCAL_YAW, vx=SPEED)
                sent.append(stamp)
                stamp += 1
            time.sleep(0.1)

    streamer = threading.Thread(target=stream, daemon=True)
    streamer.start()
    time.sleep(0.6)
    assert _set(node, manifest_path=str(other)).successful
    assert node.live_params.wait_loaded(20.0)
    time.sleep(0.6)
    stop.set()
    streamer.join()
    assert ros.wait_for(lambda: _counted(client) == len(sent), 10.0, poll=0.2)
    answers = client.got[OUTPUT_ANCHOR_SET]
    names = [a.set_name for a in answers]
    assert any(builds[n][0] == manifest for n in names) and builds[names[-1]][0] == other
    for aset in answers:  # every answer: the named set's anchors, placed (never another build)
        local = builds[aset.set_name][1]
        assert aset.k_total == local.shape[0]
        kept = local[np.asarray(aset.anchor_ids)]
        c, s = math.cos(FOCAL_YAW), math.sin(FOCAL_YAW)
        xy = np.frombuffer(aset.xy, dtype=np.float32).reshape(kept.shape)
        np.testing.assert_allclose(
            xy[..., 0], c * kept[..., 0] - s * kept[..., 1] + FOCAL_XY[0], atol=1e-3
        )
    digests = {s.name: s.metadata["sha256"] for s in load_manifest(other).load_served().values()}
    last = client.got[OUTPUT_SELECTION][-1]
    assert last.set_sha256 == digests[last.set_name]
    diag = client.diagnostic_values()
    assert diag["manifests_loaded"] == "1" and diag["sets_published"] == "2"


def _counted(client: NodeClient) -> int:
    d = client.diagnostic_values()
    keys = ("answered", "rejected", "dropped.superseded", "dropped.overflow", "lost")
    return sum(int(d[k]) for k in keys)
