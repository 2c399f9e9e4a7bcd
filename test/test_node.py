"""trajset_node with real messages: map + odometry in, anchors out (SPEC section 6)."""

from __future__ import annotations

import math
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from conftest import REPO_ROOT, RosHarness
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from support.fixture_map import (
    AGAINST_XY,
    AGAINST_YAW,
    FOCAL_XY,
    FOCAL_YAW,
    STRAIGHT_XY,
    STRAIGHT_YAW,
    drivable_union,
    exact_inside,
    shifted_map_json,
)
from support.off_road import off_road_pose
from support.sets import write_fixture_sets
from visualization_msgs.msg import Marker

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.ros.anchor_msgs import anchors_from_msg
from trajset_ros.ros.client import NodeClient, node_command
from trajset_ros.ros.harness import RosContext
from trajset_ros.ros.node import TrajsetNode
from trajset_ros.ros.params import GROUP_CLASSIFIER, PARAMS, ParameterError
from trajset_ros.ros.qos import MAP_QOS
from trajset_ros.ros.reference import cloud_to_arrays
from trajset_ros.ros.topics import OUTPUT_MARKERS, OUTPUTS
from trajset_ros.ros.track_msgs import odometry_msg
from trajset_ros.sets.artifacts import ArtifactError, load_manifest

SPEED = 1.85  # twist of every track state sent
STRICT_DAC: dict[str, Any] = {  # the paper's rule
    "dac.margin_m": 0.0,
    "dac.min_kept": 0,
    "dac.off_road_unpruned": False,
}


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_fixture_sets(tmp_path_factory.mktemp("node_sets"))


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


def _client(ros: RosHarness, markers: bool = True) -> NodeClient:
    outputs = [k for k in OUTPUTS if markers or k != OUTPUT_MARKERS]
    return NodeClient(ros.node("trajset_test_client"), outputs=outputs, diagnostics=True)


def _send(
    client: NodeClient,
    track: str,
    xy: tuple[float, float],
    yaw: float,
    stamp_ns: int,
    frame: str = "map",
    quat: tuple[float, float, float, float] | None = None,
) -> None:
    client.send_track(track, stamp_ns, *xy, yaw, vx=SPEED, frame_id=frame, orientation=quat)


def _node(ros: RosHarness, manifest: Path, **params: Any) -> TrajsetNode:
    overrides = [Parameter("manifest_path", value=str(manifest))]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    node = TrajsetNode(context=ros.context, parameter_overrides=overrides)
    ros.add(node)
    return node


def _start(
    ros: RosHarness, manifest: Path, markers_subscribed: bool = True, **params: Any
) -> tuple[TrajsetNode, NodeClient]:
    node = _node(ros, manifest, **{"diagnostics_period_s": 0.2, **params})
    client = _client(ros, markers=markers_subscribed)
    assert client.wait_connected()
    return node, client


def _start_with_map(
    ros: RosHarness, manifest: Path, map_path: Path, **overrides: Any
) -> tuple[TrajsetNode, NodeClient]:
    """A node (parameter overrides) and its client, the fixture map in force."""
    node, client = _start(ros, manifest, **overrides)
    client.send_map(map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    return node, client


def test_fixture_scene_gives_intersection_and_only_drivable_anchors(
    ros: RosHarness, manifest: Path, fixture_map_path: Path, fixture_map: VectorMap
) -> None:
    _, client = _start_with_map(ros, manifest, fixture_map_path, **STRICT_DAC)
    stamp = 1_700_000_049_123_456_789
    _send(client, "138951", FOCAL_XY, FOCAL_YAW, stamp)
    (scene,) = client.wait_scenes(1)
    assert ros.wait_for(lambda: client.count("anchor_cloud") == 1 and client.count("markers") == 1)
    assert scene["valid"] is True and scene["reason"] is None
    assert scene["track_id"] == "138951" and scene["scene_type"] == "intersection"
    assert scene["stamp"] == {"sec": stamp // 10**9, "nanosec": stamp % 10**9}
    served = load_manifest(manifest).load_served()["intersection"]
    assert scene["set_name"] == served.name and scene["k_total"] == served.size
    cloud = client.got["anchor_cloud"][0]
    # The cloud carries the input's stamp and the output frame.
    assert (cloud.header.stamp.sec, cloud.header.stamp.nanosec) == divmod(stamp, 10**9)
    assert cloud.header.frame_id == "map"
    xy, cloud_ids = cloud_to_arrays(cloud)
    anchors = anchors_from_msg(client.got["anchors"][0])
    ids = np.array(client.got["anchor_ids"][0].data, dtype=np.int64)
    assert anchors.shape == (scene["k_kept"], 60, 2) and 0 < scene["k_kept"] < served.size
    assert scene["dac"] == pytest.approx(scene["k_kept"] / served.size)
    np.testing.assert_array_equal(xy, anchors)
    np.testing.assert_array_equal(cloud_ids, ids)
    # anchor_ids index the served set: the kept anchors are that set placed at the pose.
    placed = to_map_frame(served.trajectories, np.array(FOCAL_XY), FOCAL_YAW)
    np.testing.assert_allclose(anchors, placed[ids], atol=1e-3)
    # Exact polygon containment: every published anchor lies in the drivable area.
    union = drivable_union(fixture_map)
    assert exact_inside(union, anchors).all()
    (marker,) = client.got["markers"][0].markers
    assert marker.type == Marker.LINE_LIST and marker.ns == "trajset/138951"
    assert len(marker.points) == 2 * 59 * min(scene["k_kept"], 50)  # markers.max_anchors
    assert marker.header.frame_id == "map" and marker.header.stamp == cloud.header.stamp


def test_a_track_off_the_drivable_area_gets_a_flagged_fallback(
    ros: RosHarness, manifest: Path, fixture_map_path: Path, fixture_map: VectorMap
) -> None:
    off_road = {"dac.off_road_unpruned": False}  # pruned like any other: the fallback
    node, client = _start(ros, manifest, **{"dac.margin_m": 0.0, "dac.min_kept": 3, **off_road})
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    x, y, yaw = off_road_pose(fixture_map, 4.0)
    _send(client, "curb", (x, y), yaw, 11)
    _send(client, "road", FOCAL_XY, FOCAL_YAW, 12)
    scenes = {s["track_id"]: s for s in client.wait_scenes(2)}
    assert ros.wait_for(lambda: client.count("anchor_set") == 2)
    msgs = {m.track_id: m for m in client.got["anchor_set"]}
    off, on = scenes["curb"], scenes["road"]
    assert off["valid"] is True and off["dac_fallback"] is True and off["k_kept"] == 3
    assert msgs["curb"].dac_fallback is True and len(msgs["curb"].anchor_ids) == 3
    assert msgs["curb"].dac_mode == "fallback" and msgs["road"].dac_mode == "strict"
    assert on["dac_fallback"] is False and msgs["road"].dac_fallback is False


def _dropped(node: TrajsetNode) -> int:
    return node.inbox.counts.dropped


def test_several_tracks_interleaved_are_answered_each_for_its_own(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start_with_map(ros, manifest, fixture_map_path)
    tracks = {
        "focal": (FOCAL_XY, FOCAL_YAW, "intersection"),
        "straight": (STRAIGHT_XY, STRAIGHT_YAW, "non_intersection"),
        "against": (AGAINST_XY, AGAINST_YAW, "unknown"),
    }
    sent: dict[int, str] = {}
    for rnd in range(4):
        for i, (tid, (xy, yaw, _)) in enumerate(tracks.items()):
            stamp = 10**9 * (100 + rnd) + i
            sent[stamp] = tid
            _send(client, tid, xy, yaw, stamp)
    # Sent back to back: a busy node answers the latest state of each track, drops counted.
    assert ros.wait_for(lambda: client.count("scene") + _dropped(node) == len(sent), 10.0)
    assert node.inbox.counts.overflowed == 0
    scenes = client.scenes()
    assert ros.wait_for(lambda: client.count("anchor_cloud") == len(scenes))
    sets = load_manifest(manifest).load_served()
    kept: dict[str, set[int]] = {}
    for s in scenes:
        stamp = s["stamp"]["sec"] * 10**9 + s["stamp"]["nanosec"]
        tid = sent[stamp]
        assert s["track_id"] == tid and s["valid"]
        assert s["scene_type"] == tracks[tid][2]
        assert s["set_name"] == sets[tracks[tid][2]].name
        kept.setdefault(tid, set()).add(s["k_kept"])
    assert set(kept) == set(tracks) and all(len(v) == 1 for v in kept.values())
    last = {tid: stamp for stamp, tid in sent.items()}  # the latest state of each track wins
    answered = [s["stamp"]["sec"] * 10**9 + s["stamp"]["nanosec"] for s in scenes]
    assert set(last.values()) <= set(answered)

    def stamps(key: str) -> list[int]:
        return [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in client.got[key]]

    # Each cloud and each anchor set matches its input by stamp, in answer order.
    assert ros.wait_for(lambda: client.count("anchor_set") == len(scenes))
    assert stamps("anchor_cloud") == stamps("anchor_set") == answered
    for c, s in zip(client.got["anchor_cloud"], scenes, strict=True):
        assert c.height == s["k_kept"]
    diag = client.diagnostic_values()
    assert int(diag["dropped"]) == int(diag["dropped.superseded"]) == len(sent) - len(scenes)


def test_a_state_is_answered_in_its_callback_and_a_burst_during_it_latest_per_track(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start_with_map(ros, manifest, fixture_map_path)
    _send(client, "a", FOCAL_XY, FOCAL_YAW, 1)
    client.wait_scenes(1)
    # Nobody was answering: answered on the subscription callback, no hand-off to the worker.
    assert (node.counters.answered_direct, node.counters.answered_queued) == (1, 0)
    answer = node.service.answer
    slow = threading.Event()

    def slow_answer(query: Any, **kw: Any) -> Any:  # the burst's first takes 0.5 s
        if not slow.is_set():
            slow.set()
            time.sleep(0.5)
        return answer(query, **kw)

    node.service.answer = slow_answer  # type: ignore[method-assign]
    for stamp in range(2, 8):  # a2..a7 arrive while a2 is being answered
        _send(client, "a", FOCAL_XY, FOCAL_YAW, stamp)
        time.sleep(0.02)
    # The states waiting in the subscription were taken into the inbox, so the latest state
    # of the track wins over the older ones (counted), not the DDS reader queue's order.
    assert ros.wait_for(lambda: client.count("scene") + _dropped(node) == 7, 10.0)
    answered = [s["stamp"]["nanosec"] for s in client.scenes()]
    assert answered[0] == 1 and answered[-1] == 7 and len(answered) < 7
    c = node.inbox.counts
    assert c.received == 7 == c.taken + c.dropped and c.superseded == 7 - len(answered)
    counters = node.counters
    assert counters.answered_direct + counters.answered_queued == len(answered)
    diag = client.diagnostic_values()
    assert int(diag["answered.direct"]) + int(diag["answered.queued"]) == len(answered)


def test_map_replaced_mid_stream(
    ros: RosHarness, manifest: Path, fixture_map_path: Path, fixture_map: VectorMap
) -> None:
    node, client = _start_with_map(ros, manifest, fixture_map_path)
    first_id = node.service.map_state.map_id  # type: ignore[union-attr]
    _send(client, "a", FOCAL_XY, FOCAL_YAW, 1)
    client.wait_scenes(1)
    moved = shifted_map_json(fixture_map, 1000.0, -500.0)
    client.send_map(moved)
    assert ros.wait_for(
        lambda: node.service.map_state is not None and node.service.map_state.map_id != first_id,
        10.0,
    )
    moved_xy = (FOCAL_XY[0] + 1000.0, FOCAL_XY[1] - 500.0)
    # two tracks: two states of one track sent back to back may supersede (latest wins)
    _send(client, "b", FOCAL_XY, FOCAL_YAW, 2)  # now off the map
    _send(client, "a", moved_xy, FOCAL_YAW, 3)
    s1, s2, s3 = client.wait_scenes(3)
    assert s1["valid"] and s1["map_id"] == first_id
    assert not s2["valid"] and s2["reason"] == "off_map" and s2["scene_type"] == "unknown"
    assert s3["valid"] and s3["scene_type"] == "intersection" and s3["map_id"] != first_id
    assert s3["k_kept"] == s1["k_kept"]  # same geometry, moved: the same anchors survive
    assert ros.wait_for(lambda: client.count("anchor_cloud") == 2)
    a1, a3 = (anchors_from_msg(m) for m in client.got["anchors"])
    np.testing.assert_allclose(a3 - a1, np.broadcast_to([1000.0, -500.0], a1.shape), atol=2e-3)


def test_no_answer_ever_mixes_two_maps(
    ros: RosHarness, manifest: Path, fixture_map_path: Path, fixture_map: VectorMap
) -> None:
    """Maps alternate while tracks stream; a multi-threaded executor builds maps in parallel."""
    node = TrajsetNode(
        context=ros.context,
        parameter_overrides=[
            Parameter("manifest_path", value=str(manifest)),
            Parameter("markers.enabled", value=False),
        ],
    )
    ros.spin_apart(node, threads=2)  # destroyed with the harness
    client = _client(ros)
    assert client.wait_connected()
    original = fixture_map_path.read_text()
    moved = shifted_map_json(fixture_map, 1000.0, -500.0)
    client.send_map(original)
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    n = 0
    installed = node.map_builder.counts.installed
    for i in range(6):
        client.send_map(moved if i % 2 == 0 else original)
        for _ in range(15):  # tracks stream while the map builds in the background
            _send(client, "a", FOCAL_XY, FOCAL_YAW, n)
            n += 1
            time.sleep(0.004)
        # then the map is installed before the next one comes, so both maps are in force
        assert ros.wait_for(lambda n0=installed: node.map_builder.counts.installed > n0, 10.0)
        installed = node.map_builder.counts.installed
    assert ros.wait_for(lambda: client.count("scene") + _dropped(node) == n, 30.0)
    scenes = client.scenes()
    first = {s["map_id"] for s in scenes if s["valid"]}
    assert len(first) == 1  # valid answers only ever from the original map
    kept = {s["k_kept"] for s in scenes if s["valid"]}
    assert len(kept) == 1
    reasons = {s["reason"] for s in scenes if not s["valid"]}
    assert reasons <= {"off_map"}
    assert len({s["map_id"] for s in scenes}) == 2  # both maps were in force at times


def test_bad_inputs_leave_the_node_alive_counted_and_silent(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest)
    stamp = iter(range(1, 1000))
    _send(client, "early", FOCAL_XY, FOCAL_YAW, next(stamp))  # no map yet
    client.wait_scenes(1)
    client.send_map('{"lane_segments": {"1": ')  # malformed JSON
    assert ros.wait_for(lambda: node.counters.maps_rejected["malformed_json"] == 1)
    client.send_map('{"lane_segments": {}}')  # JSON, not a map
    assert ros.wait_for(lambda: node.counters.maps_rejected["invalid_map"] == 1)
    _send(client, "early", FOCAL_XY, FOCAL_YAW, next(stamp))  # still no map
    client.wait_scenes(2)
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    _send(client, "nan", (math.nan, FOCAL_XY[1]), FOCAL_YAW, next(stamp))
    _send(client, "nanyaw", FOCAL_XY, FOCAL_YAW, next(stamp), quat=(0.0, 0.0, 0.0, 0.0))
    _send(client, "far", (FOCAL_XY[0] + 5000.0, FOCAL_XY[1]), FOCAL_YAW, next(stamp))
    _send(client, "odom", FOCAL_XY, FOCAL_YAW, next(stamp), frame="odom")
    _send(client, "", FOCAL_XY, FOCAL_YAW, next(stamp))
    scenes = client.wait_scenes(7)
    want = ["no_map", "no_map", "nan_pose", "nan_pose", "off_map", "wrong_frame", "no_track_id"]
    assert [s["reason"] for s in scenes] == want
    assert all(not s["valid"] and s["scene_type"] == "unknown" and s["k_kept"] == 0 for s in scenes)
    assert all(s["set_name"] is None for s in scenes)
    time.sleep(0.3)
    assert client.count("anchors") == client.count("anchor_cloud") == 0
    assert client.count("anchor_ids") == client.count("markers") == 0
    diag = client.diagnostic_values()
    assert diag["map_loaded"] == "true" and diag["answered"] == "0"
    assert diag["rejected"] == "7"
    assert (diag["rejected.no_map"], diag["rejected.nan_pose"]) == ("2", "2")
    assert (diag["rejected.off_map"], diag["rejected.wrong_frame"]) == ("1", "1")
    assert diag["rejected.no_track_id"] == "1"
    assert diag["maps_rejected.malformed_json"] == "1" and diag["maps_rejected.invalid_map"] == "1"
    assert diag["maps_received"] == "3"
    # Still alive and answering.
    _send(client, "138951", FOCAL_XY, FOCAL_YAW, next(stamp))
    scenes = client.wait_scenes(8)
    assert scenes[-1]["valid"] and scenes[-1]["scene_type"] == "intersection"
    assert ros.wait_for(lambda: client.count("anchor_cloud") == 1)
    diag = client.diagnostic_values()
    assert diag["answered"] == "1" and float(diag["latency_p50_ms"]) > 0.0
    assert diag["sets_loaded"] == "3"


def test_diagnostics_before_the_map(ros: RosHarness, manifest: Path) -> None:
    _, client = _start(ros, manifest)
    diag = client.diagnostic_values()
    assert diag["map_loaded"] == "false" and diag["answered"] == "0"
    with client.lock:
        status = client.got["diag"][-1].status[0]
    assert status.level == status.WARN and "no map" in status.message


def test_actor_frame_and_no_markers(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest, output_frame="actor", **{"markers.enabled": False})
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    _send(client, "t1", FOCAL_XY, FOCAL_YAW, 5)
    client.wait_scenes(1)
    assert ros.wait_for(lambda: client.count("anchor_cloud") == 1)
    cloud = client.got["anchor_cloud"][0]
    assert cloud.header.frame_id == "t1/actor"
    xy, ids = cloud_to_arrays(cloud)
    served = load_manifest(manifest).load_served()["intersection"]
    np.testing.assert_array_equal(xy, served.trajectories[ids])
    time.sleep(0.2)
    assert client.count("markers") == 0


def _flat_yaml_params(path: Path) -> dict[str, Any]:
    doc = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    out: dict[str, Any] = {}

    def walk(d: dict[str, Any], prefix: str) -> None:
        for k, v in d.items():
            if isinstance(v, dict):
                walk(v, f"{prefix}{k}.")
            else:
                out[prefix + k] = v

    walk(doc, "")
    return out


def test_config_file_declares_exactly_the_node_parameters(ros: RosHarness, manifest: Path) -> None:
    params = _flat_yaml_params(REPO_ROOT / "config" / "trajset_node.yaml")
    params["manifest_path"] = str(manifest)
    node = _node(ros, manifest, **params)
    assert set(params) == set(node.params)
    for name, value in params.items():
        assert node.get_parameter(name).value == value
        assert node.describe_parameter(name).description
        live = next(s.live for s in PARAMS if s.name == name)
        assert node.describe_parameter(name).read_only is not live


def test_config_file_defaults_equal_the_code_defaults() -> None:
    params = _flat_yaml_params(REPO_ROOT / "config" / "trajset_node.yaml")
    classifier = ClassifierSettings()
    specs = {spec.name: spec for spec in PARAMS}
    assert set(params) == set(specs)
    for name, value in params.items():
        spec = specs[name]
        if spec.group == GROUP_CLASSIFIER:  # the one home of the classifier defaults
            assert spec.setting(value) == getattr(classifier, spec.field), name
        assert type(value) is type(spec.default) and value == spec.default, name


def test_topics_types_and_qos(ros: RosHarness, manifest: Path) -> None:
    node = _node(ros, manifest, input_depth=7, output_depth=3)
    qos = node.sub_map.qos_profile
    assert node.sub_map.topic_name == "/trajset_node/input/vector_map"
    assert (qos.history, qos.depth) == (HistoryPolicy.KEEP_LAST, 1)
    assert qos.reliability == ReliabilityPolicy.RELIABLE
    assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    track = node.sub_track.qos_profile
    assert node.sub_track.topic_name == "/trajset_node/input/focal_track"
    assert (track.history, track.depth) == (HistoryPolicy.KEEP_LAST, 7)
    assert track.reliability == ReliabilityPolicy.BEST_EFFORT  # matches either publisher
    assert track.durability == DurabilityPolicy.VOLATILE
    types = dict(node.get_topic_names_and_types())
    want = {
        "/trajset_node/input/vector_map": "std_msgs/msg/String",
        "/trajset_node/input/focal_track": "nav_msgs/msg/Odometry",
        "/trajset_node/output/anchor_set": "trajset_msgs/msg/AnchorSet",
        "/trajset_node/output/anchors": "std_msgs/msg/Float32MultiArray",
        "/trajset_node/output/anchor_cloud": "sensor_msgs/msg/PointCloud2",
        "/trajset_node/output/anchor_ids": "std_msgs/msg/UInt32MultiArray",
        "/trajset_node/output/markers": "visualization_msgs/msg/MarkerArray",
        "/trajset_node/output/scene": "std_msgs/msg/String",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    assert all(types.get(topic) == [t] for topic, t in want.items()), types
    services = dict(node.get_service_names_and_types())
    assert services["/trajset_node/get_anchor_set"] == ["trajset_msgs/srv/GetAnchorSet"]
    for pub in node.outputs.pubs.values():
        out = pub.qos_profile
        assert (out.history, out.depth) == (HistoryPolicy.KEEP_LAST, 3)
        assert out.reliability == ReliabilityPolicy.RELIABLE
        assert out.durability == DurabilityPolicy.VOLATILE


def test_qos_of_both_subscriptions_can_be_overridden_from_a_params_file(
    manifest: Path, tmp_path: Path
) -> None:
    params = tmp_path / "qos.yaml"
    track, vmap = "/trajset_node/input/focal_track", "/trajset_node/input/vector_map"
    out = "/trajset_node/output/anchor_selection"
    doc = {
        "/**": {
            "ros__parameters": {
                "manifest_path": str(manifest),
                "qos_overrides": {
                    track: {"subscription": {"reliability": "reliable", "depth": 3}},
                    vmap: {"subscription": {"durability": "volatile"}},
                    out: {"publisher": {"reliability": "best_effort", "depth": 2}},
                },
            }
        }
    }
    params.write_text(yaml.safe_dump(doc))
    with RosContext(args=["--ros-args", "--params-file", str(params)]) as ros:
        node = ros.add(TrajsetNode(context=ros.context))
        got = node.sub_track.qos_profile
        assert (got.reliability, got.depth) == (ReliabilityPolicy.RELIABLE, 3)
        assert node.sub_map.qos_profile.durability == DurabilityPolicy.VOLATILE
        assert node.sub_map.qos_profile.reliability == ReliabilityPolicy.RELIABLE  # kept
        pub = node.outputs.pubs["anchor_selection"].qos_profile  # publishers take overrides too
        assert (pub.reliability, pub.depth) == (ReliabilityPolicy.BEST_EFFORT, 2)
        # the overrides went to the node's own copies, not the shared profile constants
        assert MAP_QOS.durability == DurabilityPolicy.TRANSIENT_LOCAL


def test_a_bad_qos_override_is_one_line_and_exit_2(manifest: Path, tmp_path: Path) -> None:
    params = tmp_path / "bad_qos.yaml"
    topic = "/trajset_node/output/anchor_set"
    doc = {
        "/**": {
            "ros__parameters": {"qos_overrides": {topic: {"publisher": {"reliability": "bogus"}}}}
        }
    }
    params.write_text(yaml.safe_dump(doc))
    cmd = node_command(f"manifest_path:={manifest}", args=("--params-file", str(params)))
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert out.returncode == 2 and len(lines) == 1, out.stderr
    assert "qos_overrides" in lines[0] and "bogus" in lines[0] and "Traceback" not in out.stderr


def test_a_best_effort_sensor_data_publisher_is_answered(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    _, client = _start_with_map(ros, manifest, fixture_map_path)
    pub = ros.node("sensor_data_tracker").create_publisher(
        Odometry, "/trajset_node/input/focal_track", qos_profile_sensor_data
    )
    assert ros.wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
    pub.publish(odometry_msg("be", 77, *FOCAL_XY, FOCAL_YAW))
    (scene,) = client.wait_scenes(1)
    assert scene["valid"] and scene["track_id"] == "be"


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("output_frame", "odom"),
        ("classifier.search_radius_m", -1.0),
        ("classifier.heading_threshold_deg", 270.0),
        ("classifier.dfs_roots", "leaves"),
        ("classifier.tag_rule", "most"),
        ("dac.raster_resolution_m", 0.0),
        ("dac.margin_m", -0.5),
        ("dac.min_kept", -1),
        ("markers.max_anchors", 0),
        ("kernel_threads", 0),
        ("diagnostics_period_s", 0.0),
        ("map_frame", ""),
        ("classifier.search_radius_m", "five"),  # wrong type
        ("dac.enabled", 1),  # wrong type
    ],
)
def test_bad_parameter_is_refused_with_its_name(
    ros: RosHarness, manifest: Path, name: str, value: Any
) -> None:
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        _node(ros, manifest, **{name: value})


def test_missing_manifest_is_refused(ros: RosHarness, tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="manifest_path"):
        TrajsetNode(context=ros.context)
    with pytest.raises(ArtifactError, match="manifest"):
        _node(ros, tmp_path / "nowhere")


def test_console_entry_refuses_a_bad_parameter_and_exits_2(manifest: Path) -> None:
    cmd = node_command(f"manifest_path:={manifest}", "output_frame:=odom")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "output_frame" in proc.stderr + proc.stdout


def test_markers_payload_deserializes(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest, **{"markers.max_anchors": 3})
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    _send(client, "m", FOCAL_XY, FOCAL_YAW, 9)
    assert ros.wait_for(lambda: client.count("markers") == 1 and client.count("anchors") == 1)
    (marker,) = client.got["markers"][0].markers
    anchors = anchors_from_msg(client.got["anchors"][0])
    pts = np.array([(p.x, p.y) for p in marker.points])
    assert pts.shape == (3 * 59 * 2, 2)
    np.testing.assert_array_equal(pts[0::2].reshape(3, 59, 2), anchors[:3, :-1])
    np.testing.assert_array_equal(pts[1::2].reshape(3, 59, 2), anchors[:3, 1:])


def test_lazy_outputs_are_built_only_while_subscribed(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node = _node(ros, manifest, diagnostics_period_s=0.2)
    client = NodeClient(ros.node("anchor_set_only"), outputs=["anchor_set"], diagnostics=True)
    assert client.wait_connected()
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    for i in range(3):
        assert client.request(odometry_msg("138951", 1_000 + i, *FOCAL_XY, FOCAL_YAW))
    assert node.counters.answered == 3 and node.counters.published["anchor_set"] == 3
    lazy = ("anchors", "anchor_cloud", "anchor_ids", "markers", "scene")
    assert all(node.counters.published[k] == 0 for k in lazy)
    diag = client.diagnostic_values()
    assert diag["outputs_active"] == "anchor_set"
    assert all(diag[f"output.{k}.active"] == "false" for k in lazy)
    client.subscribe(OUTPUT_MARKERS)
    client.subscribe("anchor_cloud")
    assert ros.wait_for(lambda: node.outputs.pubs["markers"].get_subscription_count() > 0, 10.0)
    assert ros.wait_for(
        lambda: node.outputs.pubs["anchor_cloud"].get_subscription_count() > 0, 10.0
    )
    assert client.request(odometry_msg("138951", 2_000, *FOCAL_XY, FOCAL_YAW))
    assert ros.wait_for(lambda: client.count("markers") == 1 and client.count("anchor_cloud") == 1)
    assert node.counters.markers_published == 1
    assert node.counters.published["anchors"] == node.counters.published["scene"] == 0
    diag = client.diagnostic_values()
    assert diag["markers_published"] == "1" and diag["published.anchor_cloud"] == "1"
    assert diag["outputs_active"] == "anchor_set,anchor_cloud,markers"
    assert diag["output.anchor_cloud.active"] == "true"


def test_service_gives_the_same_answer_as_the_topic(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest)
    msg = odometry_msg("138951", 4_242, *FOCAL_XY, FOCAL_YAW, vx=SPEED)
    early = client.call(msg)  # no map yet: rejected with the reason, nothing as valid
    assert not early.valid and early.reason == "no_map"
    assert early.anchor_set.k_total == 0 and len(early.anchor_set.xy) == 0
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    assert client.request(msg)
    assert ros.wait_for(lambda: client.count("anchor_set") == 1)
    topic = client.got["anchor_set"][0]
    resp = client.call(msg)
    assert resp.valid and resp.reason == ""
    got = resp.anchor_set
    assert got.header == topic.header and got.header.stamp.nanosec == 4_242
    assert (got.track_id, got.scene_type, got.cluster, got.set_name, got.k_total) == (
        topic.track_id,
        "intersection",
        "intersection",
        topic.set_name,
        topic.k_total,
    )
    assert list(got.anchor_ids) == list(topic.anchor_ids) and got.xy == topic.xy
    assert got.dac == topic.dac and 0 < len(got.anchor_ids) < got.k_total
    anchors = anchors_from_msg(client.got["anchors"][0])
    np.testing.assert_array_equal(np.frombuffer(got.xy, np.float32).reshape(anchors.shape), anchors)
    bad = client.call(odometry_msg("x", 1, *FOCAL_XY, FOCAL_YAW, frame_id="odom"))
    assert not bad.valid and bad.reason == "wrong_frame"
    diag = client.diagnostic_values()
    assert (diag["service_requests"], diag["service_rejected"]) == ("3", "2")


@pytest.mark.parametrize(
    ("manifest_text", "arg", "named"),
    [
        (None, "manifest_path:=", "manifest_path"),  # rcl refuses the empty rule
        ('{"format_version": 1, "sets": ', None, "manifest.json"),  # malformed JSON
        (  # a field of the wrong type (TypeError inside the loader)
            '{"format_version": 1, "sets": {"a": {"file": 7}}, '
            '"serve": {"intersection": "a", "non_intersection": "a", "unknown": "a"}}',
            None,
            "sets.a.file",
        ),
    ],
)
def test_console_entry_refuses_a_bad_manifest_with_one_line_and_exit_2(
    tmp_path: Path, manifest_text: str | None, arg: str | None, named: str
) -> None:
    if manifest_text is not None:
        (tmp_path / "manifest.json").write_text(manifest_text)
    rule = arg if arg is not None else f"manifest_path:={tmp_path}"
    cmd = node_command(rule)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 2, out
    assert "Traceback" not in out and named in out.strip().splitlines()[-1], out
