"""trajset_node with real messages: map + odometry in, anchors out (SPEC section 6)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from anchor_fixtures import (
    AGAINST_XY,
    AGAINST_YAW,
    FOCAL_XY,
    FOCAL_YAW,
    STRAIGHT_XY,
    STRAIGHT_YAW,
    build_artifacts,
    drivable_union,
    exact_inside,
    shifted_map_json,
)
from conftest import REPO_ROOT, RosHarness
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float32MultiArray, String, UInt32MultiArray
from visualization_msgs.msg import Marker, MarkerArray

from trajset_ros.av2.vector_map import VectorMap
from trajset_ros.core.geometry import quaternion_from_yaw, to_map_frame
from trajset_ros.ros.anchor_msgs import anchors_from_msg, cloud_to_arrays
from trajset_ros.ros.node import ParameterError, TrajsetNode
from trajset_ros.sets.artifacts import ArtifactError, load_manifest

MAP_QOS = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_artifacts(tmp_path_factory.mktemp("node_sets"))


@pytest.fixture(scope="module")
def fixture_map(fixture_map_path: Path) -> VectorMap:
    return VectorMap.from_file(fixture_map_path)


class Client:
    """Publishes the map and track states, records every output of one trajset_node."""

    def __init__(
        self, ros: RosHarness, target: str = "/trajset_node", markers: bool = True
    ) -> None:
        self.node: Node = ros.node("trajset_test_client")
        self.target = target
        self.lock = threading.Lock()
        self.got: dict[str, list[Any]] = {
            k: [] for k in ("anchors", "anchor_cloud", "anchor_ids", "scene", "markers", "diag")
        }
        n = self.node
        n.create_subscription(
            Float32MultiArray, f"{target}/output/anchors", self._rec("anchors"), 50
        )
        n.create_subscription(
            PointCloud2, f"{target}/output/anchor_cloud", self._rec("anchor_cloud"), 50
        )
        n.create_subscription(
            UInt32MultiArray, f"{target}/output/anchor_ids", self._rec("anchor_ids"), 50
        )
        n.create_subscription(String, f"{target}/output/scene", self._rec("scene"), 50)
        if markers:
            self.subscribe_markers()
        n.create_subscription(DiagnosticArray, "/diagnostics", self._rec("diag"), 50)
        self.pub_map = n.create_publisher(String, f"{target}/input/vector_map", MAP_QOS)
        self.pub_track = n.create_publisher(Odometry, f"{target}/input/focal_track", 100)
        self.ros = ros

    def subscribe_markers(self) -> None:
        self.node.create_subscription(
            MarkerArray, f"{self.target}/output/markers", self._rec("markers"), 50
        )

    def _rec(self, key: str) -> Any:
        def cb(msg: Any) -> None:
            with self.lock:
                self.got[key].append(json.loads(msg.data) if key == "scene" else msg)

        return cb

    def count(self, key: str) -> int:
        with self.lock:
            return len(self.got[key])

    def scenes(self) -> list[dict[str, Any]]:
        with self.lock:
            return list(self.got["scene"])

    def connect(self) -> None:
        assert self.ros.wait_for(
            lambda: (
                self.pub_track.get_subscription_count() > 0
                and self.pub_map.get_subscription_count() > 0
                and self.node.count_publishers("/trajset_node/output/scene") > 0
            ),
            timeout=10.0,
        )
        time.sleep(0.2)  # let the outputs' subscriptions match too

    def send_map(self, text: str) -> None:
        self.pub_map.publish(String(data=text))

    def send_track(
        self,
        track: str,
        xy: tuple[float, float],
        yaw: float,
        stamp_ns: int,
        frame: str = "map",
        quat: tuple[float, float, float, float] | None = None,
    ) -> None:
        m = Odometry()
        m.header.frame_id = frame
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        m.child_frame_id = track
        m.pose.pose.position.x, m.pose.pose.position.y = xy
        qx, qy, qz, qw = quat if quat is not None else quaternion_from_yaw(yaw)
        o = m.pose.pose.orientation
        o.x, o.y, o.z, o.w = qx, qy, qz, qw
        m.twist.twist.linear.x = 1.85
        self.pub_track.publish(m)

    def wait_scenes(self, n: int, timeout: float = 10.0) -> list[dict[str, Any]]:
        assert self.ros.wait_for(lambda: self.count("scene") >= n, timeout), (
            f"{self.count('scene')} of {n} scene messages"
        )
        return self.scenes()

    def diag_values(self, timeout: float = 5.0) -> dict[str, str]:
        start = self.count("diag")
        assert self.ros.wait_for(lambda: self.count("diag") > start, timeout)
        with self.lock:
            arr = self.got["diag"][-1]
        (status,) = [s for s in arr.status if s.name.startswith("trajset_node")]
        return {kv.key: kv.value for kv in status.values}


def _node(ros: RosHarness, manifest: Path, **params: Any) -> TrajsetNode:
    overrides = [Parameter("manifest_path", value=str(manifest))]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    node = TrajsetNode(context=ros.context, parameter_overrides=overrides)
    ros.add(node)
    return node


def _start(
    ros: RosHarness, manifest: Path, markers_subscribed: bool = True, **params: Any
) -> tuple[TrajsetNode, Client]:
    node = _node(ros, manifest, **{"diagnostics_period_s": 0.2, **params})
    client = Client(ros, markers=markers_subscribed)
    client.connect()
    return node, client


def test_fixture_scene_gives_intersection_and_only_drivable_anchors(
    ros: RosHarness, manifest: Path, fixture_map_path: Path, fixture_map: VectorMap
) -> None:
    node, client = _start(ros, manifest)
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    stamp = 1_700_000_049_123_456_789
    client.send_track("138951", FOCAL_XY, FOCAL_YAW, stamp)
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


def test_several_tracks_interleaved_are_answered_each_for_its_own(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest)
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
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
            client.send_track(tid, xy, yaw, stamp)
    scenes = client.wait_scenes(len(sent))
    assert ros.wait_for(lambda: client.count("anchor_cloud") == len(sent))
    sets = load_manifest(manifest).load_served()
    kept: dict[str, set[int]] = {}
    for s in scenes:
        stamp = s["stamp"]["sec"] * 10**9 + s["stamp"]["nanosec"]
        tid = sent[stamp]
        assert s["track_id"] == tid and s["valid"]
        assert s["scene_type"] == tracks[tid][2]
        assert s["set_name"] == sets[tracks[tid][2]].name
        kept.setdefault(tid, set()).add(s["k_kept"])
    assert all(len(v) == 1 for v in kept.values())  # same pose, same answer every round
    # Responses come in input order; each cloud matches its input by stamp.
    cloud_stamps = [
        c.header.stamp.sec * 10**9 + c.header.stamp.nanosec for c in client.got["anchor_cloud"]
    ]
    assert cloud_stamps == sorted(sent)
    for c, s in zip(client.got["anchor_cloud"], scenes, strict=True):
        assert c.height == s["k_kept"]


def test_map_replaced_mid_stream(
    ros: RosHarness, manifest: Path, fixture_map_path: Path, fixture_map: VectorMap
) -> None:
    node, client = _start(ros, manifest)
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    first_id = node.service.map_state.map_id  # type: ignore[union-attr]
    client.send_track("a", FOCAL_XY, FOCAL_YAW, 1)
    client.wait_scenes(1)
    moved = shifted_map_json(fixture_map, 1000.0, -500.0)
    client.send_map(moved)
    assert ros.wait_for(
        lambda: node.service.map_state is not None and node.service.map_state.map_id != first_id,
        10.0,
    )
    moved_xy = (FOCAL_XY[0] + 1000.0, FOCAL_XY[1] - 500.0)
    client.send_track("a", FOCAL_XY, FOCAL_YAW, 2)  # now off the map
    client.send_track("a", moved_xy, FOCAL_YAW, 3)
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
    executor = MultiThreadedExecutor(num_threads=2, context=ros.context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        client = Client(ros)
        client.connect()
        original = fixture_map_path.read_text()
        moved = shifted_map_json(fixture_map, 1000.0, -500.0)
        client.send_map(original)
        assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
        n = 0
        for i in range(6):
            client.send_map(moved if i % 2 == 0 else original)
            for _ in range(15):
                client.send_track("a", FOCAL_XY, FOCAL_YAW, n)
                n += 1
                time.sleep(0.004)
        scenes = client.wait_scenes(n, timeout=30.0)
        first = {s["map_id"] for s in scenes if s["valid"]}
        assert len(first) == 1  # valid answers only ever from the original map
        kept = {s["k_kept"] for s in scenes if s["valid"]}
        assert len(kept) == 1
        reasons = {s["reason"] for s in scenes if not s["valid"]}
        assert reasons <= {"off_map"}
        assert len({s["map_id"] for s in scenes}) == 2  # both maps were in force at times
    finally:
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()


def test_bad_inputs_leave_the_node_alive_counted_and_silent(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest)
    stamp = iter(range(1, 1000))
    client.send_track("early", FOCAL_XY, FOCAL_YAW, next(stamp))  # no map yet
    client.wait_scenes(1)
    client.send_map('{"lane_segments": {"1": ')  # malformed JSON
    assert ros.wait_for(lambda: node.maps_rejected["malformed_json"] == 1)
    client.send_map('{"lane_segments": {}}')  # JSON, not a map
    assert ros.wait_for(lambda: node.maps_rejected["invalid_map"] == 1)
    client.send_track("early", FOCAL_XY, FOCAL_YAW, next(stamp))  # still no map
    client.wait_scenes(2)
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    client.send_track("nan", (math.nan, FOCAL_XY[1]), FOCAL_YAW, next(stamp))
    client.send_track("nanyaw", FOCAL_XY, FOCAL_YAW, next(stamp), quat=(0.0, 0.0, 0.0, 0.0))
    client.send_track("far", (FOCAL_XY[0] + 5000.0, FOCAL_XY[1]), FOCAL_YAW, next(stamp))
    client.send_track("odom", FOCAL_XY, FOCAL_YAW, next(stamp), frame="odom")
    client.send_track("", FOCAL_XY, FOCAL_YAW, next(stamp))
    scenes = client.wait_scenes(7)
    want = ["no_map", "no_map", "nan_pose", "nan_pose", "off_map", "wrong_frame", "no_track_id"]
    assert [s["reason"] for s in scenes] == want
    assert all(not s["valid"] and s["scene_type"] == "unknown" and s["k_kept"] == 0 for s in scenes)
    assert all(s["set_name"] is None for s in scenes)
    time.sleep(0.3)
    assert client.count("anchors") == client.count("anchor_cloud") == 0
    assert client.count("anchor_ids") == client.count("markers") == 0
    diag = client.diag_values()
    assert diag["map_loaded"] == "true" and diag["answered"] == "0"
    assert diag["rejected"] == "7"
    assert (diag["rejected.no_map"], diag["rejected.nan_pose"]) == ("2", "2")
    assert (diag["rejected.off_map"], diag["rejected.wrong_frame"]) == ("1", "1")
    assert diag["rejected.no_track_id"] == "1"
    assert diag["maps_rejected.malformed_json"] == "1" and diag["maps_rejected.invalid_map"] == "1"
    assert diag["maps_received"] == "3"
    # Still alive and answering.
    client.send_track("138951", FOCAL_XY, FOCAL_YAW, next(stamp))
    scenes = client.wait_scenes(8)
    assert scenes[-1]["valid"] and scenes[-1]["scene_type"] == "intersection"
    assert ros.wait_for(lambda: client.count("anchor_cloud") == 1)
    diag = client.diag_values()
    assert diag["answered"] == "1" and float(diag["latency_p50_ms"]) > 0.0
    assert diag["sets_loaded"] == "3"


def test_diagnostics_before_the_map(ros: RosHarness, manifest: Path) -> None:
    _, client = _start(ros, manifest)
    diag = client.diag_values()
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
    client.send_track("t1", FOCAL_XY, FOCAL_YAW, 5)
    client.wait_scenes(1)
    assert ros.wait_for(lambda: client.count("anchor_cloud") == 1)
    cloud = client.got["anchor_cloud"][0]
    assert cloud.header.frame_id == "t1"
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
        assert node.describe_parameter(name).read_only


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("output_frame", "odom"),
        ("classifier.search_radius_m", -1.0),
        ("classifier.heading_threshold_deg", 270.0),
        ("classifier.dfs_roots", "leaves"),
        ("classifier.tag_rule", "most"),
        ("dac.raster_resolution_m", 0.0),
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
    cmd = [
        sys.executable,
        "-m",
        "trajset_ros.node",
        "--ros-args",
        "-p",
        f"manifest_path:={manifest}",
        "-p",
        "output_frame:=odom",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "output_frame" in proc.stderr + proc.stdout


def test_markers_payload_deserializes(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest, **{"markers.max_anchors": 3})
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    client.send_track("m", FOCAL_XY, FOCAL_YAW, 9)
    assert ros.wait_for(lambda: client.count("markers") == 1 and client.count("anchors") == 1)
    (marker,) = client.got["markers"][0].markers
    anchors = anchors_from_msg(client.got["anchors"][0])
    pts = np.array([(p.x, p.y) for p in marker.points])
    assert pts.shape == (3 * 59 * 2, 2)
    np.testing.assert_array_equal(pts[0::2].reshape(3, 59, 2), anchors[:3, :-1])
    np.testing.assert_array_equal(pts[1::2].reshape(3, 59, 2), anchors[:3, 1:])


def test_markers_are_built_only_while_subscribed(
    ros: RosHarness, manifest: Path, fixture_map_path: Path
) -> None:
    node, client = _start(ros, manifest, markers_subscribed=False)
    client.send_map(fixture_map_path.read_text())
    assert ros.wait_for(lambda: node.service.map_state is not None, 10.0)
    for i in range(3):
        client.send_track("138951", FOCAL_XY, FOCAL_YAW, 1_000 + i)
    client.wait_scenes(3)
    assert node.answered == 3 and node.markers_published == 0
    client.subscribe_markers()
    assert ros.wait_for(lambda: node.pub_markers.get_subscription_count() > 0, 10.0)
    client.send_track("138951", FOCAL_XY, FOCAL_YAW, 2_000)
    assert ros.wait_for(lambda: client.count("markers") == 1, 10.0)
    assert node.markers_published == 1
    assert client.diag_values()["markers_published"] == "1"
