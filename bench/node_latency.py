"""trajset_node latency: processing (callback entered -> last output published) and end to end.

Set-up: three 5,000-anchor sets (motion_profiles futures), the real fixture map, DAC on, the
default configuration (markers on, 50 anchors drawn). Track states cycle over three poses on
the map (intersection, non-intersection, unknown -> fallback set) and ten track ids.

1. Processing latency of the node, callback entry -> last publish, one message in flight at a
   time: (a) the node as its own process (``python -m trajset_ros.node``, as deployed; figures
   from its /diagnostics over the last ``--messages`` answers), every output subscribed by a
   sink in another process (so every publish is delivered, as in a real stack; the sink takes
   the serialized messages, as a C++ consumer or RViz would, instead of building Python
   objects of 23,600 marker points); (b) a ``TrajsetNode`` in this process, sharing the GIL
   with the driver, with the sink subscribed and (c) without it (only the driver's
   subscription to ``~/output/scene``: the node's own work plus publishing).
2. Same-run baseline: the straightforward implementation of the same callback (numpy placement,
   shapely containment of every point, ``.tolist()`` message filling, Marker points as objects).
3. End to end: odometry published -> anchors / anchor_cloud received by another node in this
   process, beside the floor: a relay node that answers each odometry with prebuilt messages of
   the same sizes (DDS transport and rclpy (de)serialization only). The relay's own callback
   time (entry -> last publish, the same sink subscribed) is the processing floor: what
   publishing these outputs costs before any work is done.

Run: ``.venv/bin/python bench/node_latency.py`` (``--messages``, ``--anchors`` for smaller runs).
The last line printed is one JSON object with every figure.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from trajset_ros.ros.env import ensure_local_dds

ensure_local_dds()

import numpy as np  # noqa: E402
import orjson  # noqa: E402
import rclpy  # noqa: E402
import shapely  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Point  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from node_bench_common import (  # noqa: E402
    POSES,
    build_manifest,
    percentiles_ms,
    require_fixture_map,
)
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import PointCloud2, PointField  # noqa: E402
from std_msgs.msg import (  # noqa: E402
    ColorRGBA,
    Float32MultiArray,
    Header,
    MultiArrayDimension,
    String,
    UInt32MultiArray,
)
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from trajset_ros.av2.vector_map import VectorMap  # noqa: E402
from trajset_ros.classify.lane_graph import get_lane_graph  # noqa: E402
from trajset_ros.classify.scene_type import classify_scene  # noqa: E402
from trajset_ros.core.geometry import to_map_frame, yaw_from_quaternion  # noqa: E402
from trajset_ros.ros.anchor_msgs import (  # noqa: E402
    MarkerArrayEncoder,
    anchor_cloud_msg,
    anchor_ids_msg,
    anchors_msg,
    line_list_points,
)
from trajset_ros.ros.client import NodeClient, wait_matched  # noqa: E402
from trajset_ros.ros.node import TrajsetNode  # noqa: E402
from trajset_ros.ros.topics import (  # noqa: E402
    OUTPUT_ANCHORS,
    OUTPUT_CLOUD,
    OUTPUT_SCENE,
    OUTPUTS,
)
from trajset_ros.ros.topics import OUTPUT_TYPES as TYPES  # noqa: E402
from trajset_ros.ros.track_msgs import odometry_msg  # noqa: E402
from trajset_ros.serve.anchor_service import AnchorService, ServiceSettings, TrackQuery  # noqa: E402
from trajset_ros.sets.artifacts import load_manifest  # noqa: E402


def odometry(i: int, frame: str = "map") -> Odometry:
    x, y, yaw, _ = POSES[i % len(POSES)]
    return odometry_msg(f"track{i % 10}", i + 1, x, y, yaw, vx=5.0, frame_id=frame)


def driver(node: Node, target: str, big_outputs: bool) -> NodeClient:
    """A client of ``target`` timing its outputs (scene only, or anchors and cloud too)."""
    outputs = (OUTPUT_SCENE, OUTPUT_ANCHORS, OUTPUT_CLOUD) if big_outputs else (OUTPUT_SCENE,)
    return NodeClient(node, target, outputs, keep=(), depth=100)


def run(client: NodeClient, n: int, offset: int = 0, timeout: float = 5.0) -> tuple[list[int], int]:
    """Closed loop: publish one, wait for its scene reply. Returns the stamps sent, misses."""
    stamps: list[int] = []
    missed = 0
    for i in range(offset, offset + n):
        msg = odometry(i)
        stamps.append(i + 1)
        if not client.request(msg, timeout):
            missed += 1
    return stamps, missed


def arrival_latencies(client: NodeClient, key: str, stamps: list[int]) -> list[float]:
    """Seconds from sending each stamp to its first ``key`` output (those that arrived)."""
    arrived = client.arrived[key]
    return [arrived[s] - client.sent[s] for s in stamps if s in arrived]


class BaselineNode(Node):
    """The straightforward callback: numpy placement, shapely containment, .tolist() filling."""

    def __init__(self, context: Context, manifest: Path, vector_map: VectorMap, cap: int) -> None:
        super().__init__("trajset_baseline", context=context)
        self.sets = load_manifest(manifest).load_served()
        self.graph = get_lane_graph(vector_map)
        self.union = shapely.union_all(
            [shapely.Polygon(p[:, :2]).buffer(0) for p in vector_map.drivable_areas]
        )
        shapely.prepare(self.union)
        self.cap = cap
        self.latency: list[float] = []
        self.kept: list[int] = []
        self.pubs = {k: self.create_publisher(TYPES[k], f"~/output/{k}", 10) for k in OUTPUTS}
        self.create_subscription(Odometry, "~/input/focal_track", self._on_track, 100)

    def _on_track(self, msg: Odometry) -> None:
        t0 = time.perf_counter()
        p = msg.pose.pose
        q = p.orientation
        yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w)
        xy = np.array([p.position.x, p.position.y])
        scene = classify_scene(self.graph, xy, yaw)
        s = self.sets[scene.scene_type]
        placed = to_map_frame(s.trajectories, xy, yaw)
        inside = shapely.contains_xy(self.union, placed[..., 0].ravel(), placed[..., 1].ravel())
        keep = inside.reshape(placed.shape[:2]).all(axis=1)
        ids = np.flatnonzero(keep)
        kept = placed[keep].astype(np.float32)
        k = len(ids)
        a = Float32MultiArray()
        a.layout.dim = [
            MultiArrayDimension(label="anchor", size=k, stride=k * 120),
            MultiArrayDimension(label="step", size=60, stride=120),
            MultiArrayDimension(label="xy", size=2, stride=2),
        ]
        a.data = kept.ravel().tolist()
        ids_msg = UInt32MultiArray()
        ids_msg.layout.dim = [MultiArrayDimension(label="anchor", size=k, stride=k)]
        ids_msg.data = ids.tolist()
        rec = np.empty((k, 60), dtype=[("x", "<f4"), ("y", "<f4"), ("anchor_id", "<u4")])
        rec["x"], rec["y"] = kept[..., 0], kept[..., 1]
        rec["anchor_id"] = ids[:, None]
        c = PointCloud2()
        c.header = Header(stamp=msg.header.stamp, frame_id="map")
        c.height, c.width, c.point_step, c.row_step, c.is_dense = k, 60, 12, 720, True
        c.fields = [
            PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
            PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
            PointField(name="anchor_id", offset=8, datatype=PointField.UINT32, count=1),
        ]
        c.data = rec.view(np.uint8).ravel().tolist()
        mk = Marker()
        mk.header = c.header
        mk.ns, mk.type, mk.action = f"trajset/{msg.child_frame_id}", Marker.LINE_LIST, Marker.ADD
        mk.pose.orientation.w, mk.scale.x = 1.0, 0.05
        mk.color = ColorRGBA(r=1.0, g=0.5, b=0.0, a=0.6)
        pts = []
        for traj in kept[: self.cap].tolist():
            for j in range(59):
                pts.append(Point(x=traj[j][0], y=traj[j][1]))
                pts.append(Point(x=traj[j + 1][0], y=traj[j + 1][1]))
        mk.points = pts
        self.pubs["anchor_ids"].publish(ids_msg)
        self.pubs["anchors"].publish(a)
        self.pubs["anchor_cloud"].publish(c)
        self.pubs["markers"].publish(MarkerArray(markers=[mk]))
        doc = {
            "track_id": msg.child_frame_id,
            "stamp": {"sec": msg.header.stamp.sec, "nanosec": msg.header.stamp.nanosec},
            "scene_type": scene.scene_type,
            "k_kept": k,
        }
        self.pubs["scene"].publish(String(data=json.dumps(doc)))
        self.latency.append(time.perf_counter() - t0)
        self.kept.append(k)


class RelayNode(Node):
    """The floor: answers each odometry with prebuilt messages of the node's output sizes."""

    def __init__(self, context: Context, prebuilt: list[dict[str, Any]]) -> None:
        super().__init__("trajset_floor", context=context)
        self.prebuilt = prebuilt
        self.latency: list[float] = []
        self.pubs = {k: self.create_publisher(TYPES[k], f"~/output/{k}", 10) for k in OUTPUTS}
        self.create_subscription(Odometry, "~/input/focal_track", self._on_track, 100)

    def _on_track(self, msg: Odometry) -> None:
        t0 = time.perf_counter()
        i = msg.header.stamp.nanosec - 1
        pre = self.prebuilt[i % len(self.prebuilt)]
        pre["anchor_cloud"].header.stamp = msg.header.stamp
        scene = dict(pre["scene_doc"])
        scene["stamp"] = {"sec": msg.header.stamp.sec, "nanosec": msg.header.stamp.nanosec}
        for k in ("anchor_ids", "anchors", "anchor_cloud", "markers"):
            self.pubs[k].publish(pre[k])
        self.pubs["scene"].publish(String(data=orjson.dumps(scene).decode()))
        self.latency.append(time.perf_counter() - t0)


def prebuild(manifest: Path, vector_map: VectorMap, cap: int) -> list[dict[str, Any]]:
    svc = AnchorService.from_manifest(manifest, ServiceSettings())
    svc.install_map(svc.build_map_state(vector_map))
    enc = MarkerArrayEncoder()
    out = []
    for i, (x, y, yaw, _) in enumerate(POSES):
        r = svc.answer(TrackQuery(f"track{i}", "map", i + 1, x, y, yaw))
        header = Header(frame_id="map")
        out.append(
            {
                "anchors": anchors_msg(r.anchors),
                "anchor_ids": anchor_ids_msg(r.anchor_ids),
                "anchor_cloud": anchor_cloud_msg(r.anchors, r.anchor_ids, header),
                "markers": enc.encode(
                    header, f"trajset/track{i}", ColorRGBA(), line_list_points(r.anchors, cap)
                ),
                "scene_doc": {"track_id": r.track_id, "scene_type": r.scene_type, "k": r.k_kept},
                "k_kept": r.k_kept,
            }
        )
    return out


def spin_in_thread(context: Context, *nodes: Node) -> SingleThreadedExecutor:
    ex = SingleThreadedExecutor(context=context)
    for n in nodes:
        ex.add_node(n)
    threading.Thread(target=ex.spin, daemon=True).start()
    return ex


def sink_main(prefixes: list[str]) -> None:
    """Subscriber process: takes every output of the nodes under test."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("trajset_bench_sink", context=ctx)
    counts = dict.fromkeys(OUTPUTS, 0)

    def cb(key: str) -> Any:
        def f(_: Any) -> None:
            counts[key] += 1

        return f

    for prefix in prefixes:
        for k in OUTPUTS:
            node.create_subscription(TYPES[k], f"{prefix}/output/{k}", cb(k), 100, raw=True)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    with contextlib.suppress(BaseException):  # killed by the parent
        ex.spin()


def node_process_latency(
    ctx: Context, manifest: Path, map_text: str, n: int, warmup: int, cap: int
) -> dict[str, Any]:
    """Processing latency of ``python -m trajset_ros.node`` (read from its /diagnostics)."""
    cmd = [
        sys.executable,
        "-m",
        "trajset_ros.node",
        "--ros-args",
        "-r",
        "__node:=trajset_node_proc",
        "-p",
        f"manifest_path:={manifest}",
        "-p",
        f"latency_window:={n}",
        "-p",
        "diagnostics_period_s:=0.25",
        "-p",
        f"markers.max_anchors:={cap}",
    ]
    proc = subprocess.Popen(cmd, env=dict(os.environ))
    sink = subprocess.Popen(
        [sys.executable, __file__, "--sink", "/trajset_node_proc"], env=dict(os.environ)
    )
    node = rclpy.create_node("trajset_bench_proc_driver", context=ctx)
    drv = driver(node, "/trajset_node_proc", big_outputs=False)
    diag: list[dict[str, str]] = []

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.startswith("trajset_node_proc"):
                diag.append({kv.key: kv.value for kv in st.values})

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
    ex = spin_in_thread(ctx, node)
    try:
        wait_matched(drv.pub_track, 1, timeout=60.0)
        deadline = time.monotonic() + 60.0
        while node.count_subscribers("/trajset_node_proc/output/anchor_cloud") < 1:
            if time.monotonic() > deadline:
                raise RuntimeError("sink did not subscribe")
            time.sleep(0.05)
        drv.send_map(map_text)
        while not (diag and diag[-1].get("map_loaded") == "true"):
            if time.monotonic() > deadline:
                raise RuntimeError("node process did not load the map")
            time.sleep(0.05)
        run(drv, warmup, offset=0)
        _, missed = run(drv, n, offset=warmup)
        total = warmup + n
        while not (diag and diag[-1].get("answered") == str(total)):
            if time.monotonic() > deadline + 120:
                raise RuntimeError("diagnostics did not report every answer")
            time.sleep(0.05)
        last = diag[-1]
        return {
            "p50": float(last["latency_p50_ms"]),
            "p90": float(last["latency_p90_ms"]),
            "p99": float(last["latency_p99_ms"]),
            "max": float(last["latency_max_ms"]),
            "n": int(last["latency_samples"]),
            "missed": missed,
        }
    finally:
        ex.shutdown(timeout_sec=1.0)
        for p in (proc, sink):
            p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--anchors", type=int, default=5000, help="anchors per set (default 5000)")
    ap.add_argument("--messages", type=int, default=2000, help="processing-latency messages")
    ap.add_argument("--baseline-messages", type=int, default=150)
    ap.add_argument("--e2e-messages", type=int, default=600)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--max-marker-anchors", type=int, default=50)
    ap.add_argument("--sink", nargs="*", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.sink is not None:
        sink_main(args.sink)
        return
    map_path = require_fixture_map()
    vector_map = VectorMap.from_file(map_path)
    map_text = map_path.read_text()
    tmp = Path(tempfile.mkdtemp(prefix="trajset_bench_"))
    manifest = build_manifest(tmp, args.anchors)
    print(f"sets: 3 x {args.anchors} anchors in {tmp}; map {map_path.name}")

    sink: subprocess.Popen[bytes] | None = None
    ctx = Context()
    rclpy.init(context=ctx)
    figures: dict[str, Any] = {"anchors_per_set": args.anchors, "cores": os.cpu_count()}
    try:
        node = TrajsetNode(
            context=ctx,
            parameter_overrides=[
                Parameter("manifest_path", value=str(manifest)),
                Parameter("latency_window", value=4 * (args.messages + args.warmup)),
                Parameter("markers.max_anchors", value=args.max_marker_anchors),
            ],
        )
        spin_in_thread(ctx, node)
        drv_node = rclpy.create_node("trajset_bench_driver", context=ctx)
        drv = driver(drv_node, "/trajset_node", big_outputs=False)
        spin_in_thread(ctx, drv_node)
        wait_matched(drv.pub_track, 1)
        drv.send_map(map_text)
        while node.service.map_state is None:
            time.sleep(0.01)
        figures["map_build_ms"] = round(node.service.map_state.build_seconds * 1e3, 1)

        # 1c. processing latency in this process, no subscriber but the driver's (scene).
        run(drv, args.warmup)
        n0 = node.counters.latency.count
        _, missed = run(drv, args.messages, offset=args.warmup)
        samples = node.counters.latency.since(n0)
        figures["processing_in_process_unsubscribed_ms"] = percentiles_ms(list(samples))
        print(
            "in process, outputs not subscribed: processing latency (ms): "
            f"{figures['processing_in_process_unsubscribed_ms']}"
        )
        sink = subprocess.Popen(
            [
                sys.executable,
                __file__,
                "--sink",
                "/trajset_node",
                "/trajset_baseline",
                "/trajset_floor",
            ],
            env=dict(os.environ),
        )
        wait_matched(node.pub_cloud, 1)  # the sink process
        wait_matched(node.pub_markers, 1)

        # 1a. processing latency of a node process (as deployed), outputs to the sink process.
        figures["processing_node_process_ms"] = node_process_latency(
            ctx, manifest, map_text, args.messages, args.warmup, args.max_marker_anchors
        )
        print(f"node process: processing latency (ms): {figures['processing_node_process_ms']}")

        # 1b. processing latency in this process (sharing its GIL with the driver).
        off = args.warmup + args.messages
        run(drv, args.warmup, offset=off)
        n0 = node.counters.latency.count
        _, missed = run(drv, args.messages, offset=off + args.warmup)
        samples = node.counters.latency.since(n0)
        proc = percentiles_ms(list(samples))
        figures["processing_in_process_ms"] = proc
        figures["processing_missed"] = missed
        print(f"in process: processing latency over {len(samples)} messages (ms): {proc}")

        # 2. baseline, same set-up.
        base = BaselineNode(ctx, manifest, vector_map, args.max_marker_anchors)
        spin_in_thread(ctx, base)
        base_drv_node = rclpy.create_node("trajset_bench_driver_b", context=ctx)
        base_driver = driver(base_drv_node, "/trajset_baseline", big_outputs=False)
        spin_in_thread(ctx, base_drv_node)
        wait_matched(base_driver.pub_track, 1)
        wait_matched(base.pubs["anchor_cloud"], 1)
        run(base_driver, 5)
        base.latency.clear()
        run(base_driver, args.baseline_messages, offset=5)
        bproc = percentiles_ms(base.latency)
        figures["baseline_processing_ms"] = bproc
        figures["baseline_ratio_p50"] = round(bproc["p50"] / proc["p50"], 1)
        figures["baseline_note"] = "baseline runs in this process: compare with in-process"
        print(f"baseline (shapely + .tolist()) over {len(base.latency)} messages (ms): {bproc}")
        print(f"speed-up at p50: {figures['baseline_ratio_p50']}x")

        # 3. end to end in this process, beside the DDS floor.
        e2e_node = rclpy.create_node("trajset_bench_e2e", context=ctx)
        e2e = driver(e2e_node, "/trajset_node", big_outputs=True)
        spin_in_thread(ctx, e2e_node)
        wait_matched(e2e.pub_track, 1)
        wait_matched(node.pub_cloud, 2)
        off = 2 * (args.warmup + args.messages)
        run(e2e, 20, offset=off)
        sent, missed_e2e = run(e2e, args.e2e_messages, offset=off + 20)
        lat_cloud = arrival_latencies(e2e, OUTPUT_CLOUD, sent)
        lat_anchors = arrival_latencies(e2e, OUTPUT_ANCHORS, sent)
        prebuilt = prebuild(manifest, vector_map, args.max_marker_anchors)
        relay = RelayNode(ctx, prebuilt)
        spin_in_thread(ctx, relay)
        fl_node = rclpy.create_node("trajset_bench_floor", context=ctx)
        floor = driver(fl_node, "/trajset_floor", big_outputs=True)
        spin_in_thread(ctx, fl_node)
        wait_matched(floor.pub_track, 1)
        wait_matched(relay.pubs["anchor_cloud"], 2)  # the floor driver and the sink
        wait_matched(relay.pubs["markers"], 1)
        run(floor, 20)
        relay.latency.clear()
        f_sent, missed_floor = run(floor, args.e2e_messages, offset=20)
        figures["floor_processing_ms"] = percentiles_ms(relay.latency)
        fl_cloud = arrival_latencies(floor, OUTPUT_CLOUD, f_sent)
        fl_anchors = arrival_latencies(floor, OUTPUT_ANCHORS, f_sent)
        figures["e2e_anchors_ms"] = percentiles_ms(lat_anchors)
        figures["e2e_cloud_ms"] = percentiles_ms(lat_cloud)
        figures["floor_anchors_ms"] = percentiles_ms(fl_anchors)
        figures["floor_cloud_ms"] = percentiles_ms(fl_cloud)
        figures["e2e_missed"] = missed_e2e
        figures["floor_missed"] = missed_floor
        figures["kept_per_pose"] = {
            p[3]: pre["k_kept"] for p, pre in zip(POSES, prebuilt, strict=True)
        }
        figures["message_bytes_per_pose"] = {
            p[3]: {
                "anchors": pre["k_kept"] * 480,
                "anchor_cloud": pre["k_kept"] * 720,
                "markers": len(pre["markers"]),
            }
            for p, pre in zip(POSES, prebuilt, strict=True)
        }
        print(f"kept anchors per pose: {figures['kept_per_pose']}")
        print(f"end to end odometry -> anchors (ms): {figures['e2e_anchors_ms']}")
        print(f"end to end odometry -> anchor_cloud (ms): {figures['e2e_cloud_ms']}")
        print(f"floor (relay of prebuilt messages) -> anchors (ms): {figures['floor_anchors_ms']}")
        print(f"floor -> anchor_cloud (ms): {figures['floor_cloud_ms']}")
        print(
            "processing floor (relay callback publishing prebuilt outputs, sink subscribed) "
            f"(ms): {figures['floor_processing_ms']}"
        )
        npp = figures["processing_node_process_ms"]
        figures["targets"] = {
            "processing_p50_le_2ms": npp["p50"] <= 2.0,
            "processing_p99_le_5ms": npp["p99"] <= 5.0,
        }
        figures["note"] = "2 cores of a shared VM host: noisy; re-run for figures"
    finally:
        if sink is not None:
            sink.terminate()
            sink.wait(timeout=10)
        rclpy.shutdown(context=ctx)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
    os._exit(0)  # executor threads are daemons; skip their teardown
