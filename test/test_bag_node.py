"""The real fixture scenario's bag replayed into trajset_node; its outputs recorded, read back."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import RosHarness
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader
from support.fixture_map import drivable_union, exact_inside
from support.sets import write_fixture_sets

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.bag.scene_topics import TOPIC_FOCAL, TOPIC_MAP
from trajset_ros.ros.anchor_msgs import anchors_from_msg
from trajset_ros.ros.bag.convert import collect_scenarios, convert_scene
from trajset_ros.ros.bag.play import BagPlayer
from trajset_ros.ros.bag.record import BagRecorder
from trajset_ros.ros.client import NodeClient
from trajset_ros.ros.node import TrajsetNode
from trajset_ros.ros.topics import OUTPUT_ANCHORS, OUTPUT_SCENE
from trajset_ros.sets.artifacts import load_manifest

OUT = "/trajset_node/output"
NODE_OUTPUTS = [
    f"{OUT}/anchors",
    f"{OUT}/anchor_cloud",
    f"{OUT}/anchor_ids",
    f"{OUT}/scene",
    f"{OUT}/markers",
]


def test_replay_fixture_bag_into_node_gives_intersection_and_drivable_anchors(
    ros: RosHarness,
    fixture_scenario_dir: Path,
    fixture_map_path: Path,
    tmp_path: Path,
) -> None:
    manifest = write_fixture_sets(tmp_path / "sets")
    bag = convert_scene(collect_scenarios([fixture_scenario_dir])[0], tmp_path / "bags")
    node = TrajsetNode(
        context=ros.context,
        parameter_overrides=[
            Parameter("manifest_path", value=str(manifest)),
            Parameter("dac.margin_m", value=0.0),  # the strict rule, checked below
            Parameter("dac.min_kept", value=0),
            Parameter("dac.off_road_unpruned", value=False),
        ],
    )
    ros.add(node)
    client = NodeClient(
        ros.node("bag_node_client"), outputs=(OUTPUT_SCENE, OUTPUT_ANCHORS), depth=100, inputs=False
    )
    recorder = BagRecorder(ros.node("bag_node_recorder"), NODE_OUTPUTS, tmp_path / "out.mcap")
    assert recorder.wait_for_topics(10.0), recorder.missing

    player = BagPlayer(
        ros.node("bag_node_player"),
        [bag],
        rate=50.0,
        topics=[TOPIC_MAP, TOPIC_FOCAL],
        remap={
            TOPIC_MAP: "/trajset_node/input/vector_map",
            TOPIC_FOCAL: "/trajset_node/input/focal_track",
        },
        wait_for_subscribers=10.0,
        latch_delay=1.0,
    )
    assert ros.wait_for(lambda: recorder.counts.get(f"{OUT}/scene", -1) == 0)
    stats = player.play()
    assert stats.published["/trajset_node/input/focal_track"] == 50
    # Played at 50x, one track: the node answers the latest state, the others dropped, counted.
    assert ros.wait_for(
        lambda: (
            client.count(OUTPUT_SCENE) + node.inbox.counts.dropped == 50
            and client.count(OUTPUT_ANCHORS) == client.count(OUTPUT_SCENE)
        ),
        timeout=20.0,
    ), client.count(OUTPUT_SCENE)
    scenes = client.scenes()
    n = len(scenes)
    assert ros.wait_for(lambda: recorder.counts[f"{OUT}/scene"] == n, timeout=10.0)

    assert all(s["valid"] and s["track_id"] == "138951" for s in scenes)
    last = scenes[-1]
    assert last["scene_type"] == "intersection"
    served = load_manifest(manifest).load_served()["intersection"]
    assert last["set_name"] == served.name
    # The anchors answering t=49 are all in the drivable area (exact polygon containment).
    final = anchors_from_msg(client.got[OUTPUT_ANCHORS][-1])
    assert final.shape == (last["k_kept"], 60, 2) and last["k_kept"] > 0
    assert last["dac"] == pytest.approx(last["k_kept"] / served.size)
    union = drivable_union(VectorMap.from_file(fixture_map_path))
    assert exact_inside(union, final).all()

    # The recording of the node's outputs reads back with rosbags, every message deserialized.
    out = recorder.stop()
    counts: dict[str, int] = {}
    with AnyReader([out]) as reader:
        for conn, _, raw in reader.messages():
            msg: Any = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == f"{OUT}/anchors":
                last_anchors = msg
        types = {c.topic: c.msgtype for c in reader.connections}
    assert counts[f"{OUT}/scene"] == n and counts[f"{OUT}/anchors"] == n
    assert types[f"{OUT}/anchor_cloud"] == "sensor_msgs/msg/PointCloud2"
    assert types[f"{OUT}/markers"] == "visualization_msgs/msg/MarkerArray"
    data = np.asarray(last_anchors.data, dtype=np.float32).reshape(-1, 60, 2)
    np.testing.assert_array_equal(data, final)
