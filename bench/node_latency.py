"""trajset_node latency: processing (track state received -> last output published), service.

Set-up: three 5,000-anchor sets (motion_profiles futures), the real fixture map, DAC on, the
default configuration (markers on, 50 anchors drawn). Track states cycle over three poses on
the map (intersection, non-intersection, unknown -> fallback set) and ten track ids, one in
flight at a time (closed loop on ``~/output/anchor_set``).

0-1. Node processes (``python -m trajset_ros.node``, as deployed), each with a sink process
   subscribed to one output, measured in turns (``--rounds``, each ``--messages / rounds``
   states), so the machine's load falls on all alike: the compact ``~/output/anchor_selection``
   only (no other output is built, no anchor written), ``~/output/anchor_set`` only (the
   AnchorSet built, the lazy outputs not) and, with ``--old-src DIR`` (a checkout of an earlier
   commit, e.g. ``git archive 63aa927 trajset_ros config | tar -x -C DIR``), that code's node
   with ``anchor_set`` only: the same-run baseline of the AnchorSet-only path. Processing
   p50 / p99 from each node's /diagnostics over each turn (the median over the turns), the
   ``~/get_anchor_selection`` round trip, and the selection's size (K = 5,000, every anchor
   kept: the largest it can be; and at the benchmark's poses).
2. The service round trip: ``~/get_anchor_set`` called from this process, request sent ->
   response received.
3. Every output subscribed (a second sink process takes all of them, serialized, as a C++
   consumer or RViz would): the node process's processing latency beside the floor of the
   same outputs, a relay process answering each odometry with prebuilt messages of the same
   sizes (DDS transport and rclpy serialization only), the same sink subscribed.
4. Same-run baseline: the straightforward implementation of the same callback (numpy
   placement, shapely containment of every point, ``.tolist()`` message filling, Marker points
   as objects), in this process.

Run: ``.venv/bin/python bench/node_latency.py`` (``--messages``, ``--anchors`` for smaller runs).
The last line printed is one JSON object with every figure.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from _figures import print_figures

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
from rclpy.node import Node  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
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

from trajset_ros.argoverse.vector_map import VectorMap  # noqa: E402
from trajset_ros.classify.lane_graph import get_lane_graph  # noqa: E402
from trajset_ros.classify.scene_type import classify_scene  # noqa: E402
from trajset_ros.core.geometry import to_map_frame, yaw_from_quaternion  # noqa: E402
from trajset_ros.ros.anchor_msgs import (  # noqa: E402
    MarkerArrayEncoder,
    anchor_set_msg,
    line_list_points,
)
from trajset_ros.ros.client import (  # noqa: E402
    NodeClient,
    node_command,
    stop_process,
    wait_matched,
)
from trajset_ros.ros.harness import RosContext  # noqa: E402
from trajset_ros.ros.reference import anchor_cloud_msg, anchor_ids_msg, anchors_msg  # noqa: E402
from trajset_ros.ros.selection_msgs import anchor_selection_msg  # noqa: E402
from trajset_ros.ros.topics import (  # noqa: E402
    OUTPUT_ANCHOR_SET,
    OUTPUT_SELECTION,
    OUTPUTS,
)
from trajset_ros.ros.topics import OUTPUT_TYPES as TYPES  # noqa: E402
from trajset_ros.ros.track_msgs import odometry_msg  # noqa: E402
from trajset_ros.serve.anchor_service import AnchorService  # noqa: E402
from trajset_ros.serve.query import TrackQuery  # noqa: E402
from trajset_ros.serve.settings import ServiceSettings  # noqa: E402
from trajset_ros.sets.artifacts import load_manifest  # noqa: E402


def odometry(i: int, frame: str = "map") -> Odometry:
    x, y, yaw, _ = POSES[i % len(POSES)]
    return odometry_msg(f"track{i % 10}", i + 1, x, y, yaw, vx=5.0, frame_id=frame)


def driver(node: Node, target: str, output: str = OUTPUT_ANCHOR_SET) -> NodeClient:
    """A client of ``target`` waiting for each answer on ``~/output/<output>`` (serialized)."""
    return NodeClient(node, target, (output,), raw=(output,), keep=(), depth=100)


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
        for k in ("anchor_selection", "anchor_set", "anchor_cloud"):
            pre[k].header.stamp = msg.header.stamp
        scene = dict(pre["scene_doc"])
        scene["stamp"] = {"sec": msg.header.stamp.sec, "nanosec": msg.header.stamp.nanosec}
        for k in (
            "anchor_selection",
            "anchor_set",
            "anchor_ids",
            "anchors",
            "anchor_cloud",
            "markers",
        ):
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
                "anchor_set": anchor_set_msg(r, Header(frame_id="map")),
                "anchor_selection": anchor_selection_msg(r, Header(frame_id="map"), {}),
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


def sink_main(specs: list[str]) -> None:
    """Subscriber process: takes the outputs of the nodes under test (``prefix=out1,out2``)."""
    ros = RosContext()
    node = rclpy.create_node("trajset_bench_sink", context=ros.context)

    def ignore(_: Any) -> None:
        return None

    for spec in specs:
        prefix, _, keys = spec.partition("=")
        for k in keys.split(",") if keys else OUTPUTS:
            node.create_subscription(TYPES[k], f"{prefix}/output/{k}", ignore, 100, raw=True)
    ros.add(node)
    with contextlib.suppress(BaseException):  # killed by the parent
        threading.Event().wait()


def relay_main(manifest: str, map_path: str, n: int, cap: int) -> None:
    """Relay process: answer odometry with prebuilt outputs; on SIGTERM print the last ``n``."""
    ros = RosContext()
    relay = RelayNode(
        ros.context, prebuild(Path(manifest), VectorMap.from_file(Path(map_path)), cap)
    )
    stopped = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stopped.set())
    ros.spin_apart(relay)
    relay.get_logger().info("relay ready")
    while not stopped.wait(0.1):
        pass
    print("RELAY " + json.dumps(percentiles_ms(relay.latency[-n:])), flush=True)
    os._exit(0)


def until_answered(drv: NodeClient, what: str, timeout: float = 120.0) -> None:
    """Send probe states until one is answered (publications and subscriptions matched)."""
    deadline = time.monotonic() + timeout
    i = 5 * 10**6
    while not drv.request(odometry(i), 1.0):
        i += 1
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what}: no answer")


def spawn(*args: str, stdout: Any = None) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, __file__, *args], env=dict(os.environ), stdout=stdout, text=True
    )


def stop(*procs: subprocess.Popen[str]) -> None:
    for p in procs:
        stop_process(p)


class NodeProcess:
    """``python -m trajset_ros.node`` as deployed, watched through its /diagnostics."""

    NAME = "trajset_node_proc"

    def __init__(
        self,
        ros: RosContext,
        manifest: Path,
        window: int,
        cap: int,
        params: list[str],
        output: str = OUTPUT_ANCHOR_SET,
        name: str = NAME,
        src: str | None = None,
    ) -> None:
        self.NAME = name
        env = dict(os.environ)
        # Another checkout's trajset_ros: started from that folder, ``-m`` imports it from there
        # (the working directory comes first on the path, before the venv's editable install).
        cwd = src if src is not None else None
        cmd = node_command(
            f"manifest_path:={manifest}",
            f"latency_window:={window}",
            "diagnostics_period_s:=0.25",
            f"markers.max_anchors:={cap}",
            *params,
            args=("-r", f"__node:={self.NAME}"),
        )
        self.proc = subprocess.Popen(cmd, env=env, cwd=cwd)
        self.node = rclpy.create_node(f"{name}_driver", context=ros.context)
        self.drv = driver(self.node, f"/{self.NAME}", output)
        self.output = output
        self.diag: list[dict[str, str]] = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)
        self.ex = ros.spin_apart(self.node)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.startswith(self.NAME):
                self.diag.append({kv.key: kv.value for kv in st.values})

    def wait(self, pred: Any, what: str, timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > deadline:
                raise RuntimeError(what)
            time.sleep(0.05)

    def latency(self) -> dict[str, Any]:
        """The node's processing percentiles over its latency window (every answer reported).

        The window is the node's ``latency_window`` parameter (set when it is started), not a
        count chosen here.
        """
        total = self.drv.count(self.output)
        self.wait(
            lambda: self.diag and int(self.diag[-1].get("answered", "0")) >= total,
            "diagnostics did not report every answer",
        )
        last = self.diag[-1]
        return {
            "p50": float(last["latency_p50_ms"]),
            "p90": float(last["latency_p90_ms"]),
            "p99": float(last["latency_p99_ms"]),
            "max": float(last["latency_max_ms"]),
            "n": int(last["latency_samples"]),
            "outputs_active": last["outputs_active"],
            "dropped": int(last["dropped"]),
            # answered in the subscription callback / by the answering thread (all time)
            "answered_direct": int(last.get("answered.direct", "0")),
            "answered_queued": int(last.get("answered.queued", "0")),
        }

    def close(self) -> None:
        self.ex.shutdown(timeout_sec=1.0)
        stop(self.proc)


def service_round_trips(
    drv: NodeClient, n: int, offset: int, selection: bool = False
) -> list[float]:
    """Round trips of ``~/get_anchor_set`` (or ``~/get_anchor_selection``), seconds."""
    out = []
    for i in range(offset, offset + n):
        t0 = time.perf_counter()
        if selection:
            resp = drv.call_selection(odometry(i), timeout=10.0).selection
        else:
            resp = drv.call(odometry(i), timeout=10.0)
        out.append(time.perf_counter() - t0)
        if not resp.valid:
            raise RuntimeError(f"service answer not valid: {resp.reason}")
    return out


def selection_sizes(manifest: Path, vector_map: VectorMap) -> dict[str, Any]:
    """Serialized AnchorSelection bytes: every anchor kept (DAC off), and at the poses."""
    out: dict[str, Any] = {}
    for label, settings in (("all_kept", ServiceSettings(dac_enabled=False)), ("poses", None)):
        svc = AnchorService.from_manifest(manifest, settings or ServiceSettings())
        svc.install_map(svc.build_map_state(vector_map))
        sizes = {}
        for i, (x, y, yaw, name) in enumerate(POSES):
            r = svc.answer(TrackQuery(f"track{i}", "map", i + 1, x, y, yaw))
            sel = anchor_selection_msg(r, Header(frame_id="map"), {"": "0" * 64})
            sel.set_sha256 = "0" * 64  # as the node fills it
            aset = anchor_set_msg(r, Header(frame_id="map"))
            sizes[name] = {
                "k_kept": r.k_kept,
                "selection_bytes": len(serialize_message(sel)),
                "anchor_set_bytes": len(serialize_message(aset)),
            }
        out[label] = sizes
        svc.close()
    return out


def _pooled(rounds: list[dict[str, Any]]) -> dict[str, Any]:
    """One figure of several rounds: the median of their p50 / p90 / p99, the largest max."""
    out: dict[str, Any] = {
        k: round(float(np.median([r[k] for r in rounds])), 3) for k in ("p50", "p90", "p99")
    }
    out["max"] = max(r["max"] for r in rounds)
    out["n"] = sum(r["n"] for r in rounds)
    out["missed"] = sum(r["missed"] for r in rounds)
    out["outputs_active"] = rounds[-1]["outputs_active"]
    out["answered_direct"] = rounds[-1]["answered_direct"]
    out["answered_queued"] = rounds[-1]["answered_queued"]
    return out


def connect(node_proc: NodeProcess, target: str, output: str, map_text: str) -> None:
    """Wait for the node process and the sink on ``output``, send the map, wait for it."""
    drv = node_proc.drv
    node_proc.wait(lambda: drv.pub_track is not None and drv.wait_connected(1.0), "no node")
    node_proc.wait(
        lambda: drv.node.count_subscribers(f"{target}/output/{output}") >= 2,
        "sink did not subscribe",
    )
    drv.send_map(map_text)
    node_proc.wait(
        lambda: node_proc.diag and node_proc.diag[-1].get("map_loaded") == "true", "no map"
    )
    until_answered(drv, target)


def measure(node_proc: NodeProcess, warm: int, n: int, offset: int = 0) -> dict[str, Any]:
    """Warm-up then ``n`` closed-loop states; the node's processing percentiles over them."""
    run(node_proc.drv, warm, offset=offset)
    _, missed = run(node_proc.drv, n, offset=offset + warm)
    figures = node_proc.latency()
    figures["missed"] = missed
    return figures


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--anchors", type=int, default=5000, help="anchors per set (default 5000)")
    ap.add_argument("--messages", type=int, default=2000, help="processing-latency messages")
    ap.add_argument("--service-calls", type=int, default=500)
    ap.add_argument("--baseline-messages", type=int, default=150)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--max-marker-anchors", type=int, default=50)
    ap.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="a node parameter over the defaults (repeatable, e.g. kernel_threads:=1)",
    )
    ap.add_argument(
        "--old-src",
        default=None,
        help="a checkout of an earlier commit (the folder holding its trajset_ros/ and config/): "
        "its node's anchor_set-only processing in the same run",
    )
    ap.add_argument(
        "--rounds",
        type=int,
        default=4,
        help="turns of the phase 0-1 nodes (each --messages / rounds states per turn)",
    )
    ap.add_argument("--skip-all-outputs", action="store_true", help="skip phases 3 and 4")
    ap.add_argument("--sink", nargs="*", help=argparse.SUPPRESS)
    ap.add_argument("--relay", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.sink is not None:
        sink_main(args.sink)
        return
    if args.relay is not None:
        relay_main(*args.relay, args.messages, args.max_marker_anchors)
        return
    map_path = require_fixture_map()
    vector_map = VectorMap.from_file(map_path)
    map_text = map_path.read_text()
    tmp = Path(tempfile.mkdtemp(prefix="trajset_bench_"))
    manifest = build_manifest(tmp, args.anchors)
    print(f"sets: 3 x {args.anchors} anchors in {tmp}; map {map_path.name}")
    n, warm = args.messages, args.warmup
    ros = RosContext()
    ctx = ros.context
    figures: dict[str, Any] = {
        "anchors_per_set": args.anchors,
        "cores": os.cpu_count(),
        "node_params": args.param,
    }
    procs: list[subprocess.Popen[str]] = []
    rounds = max(1, args.rounds)
    w = n // rounds  # each node's latency window: one round's answers
    figures["rounds"], figures["messages_per_round"] = rounds, w
    node_proc = NodeProcess(ros, manifest, w, args.max_marker_anchors, args.param)
    target = f"/{NodeProcess.NAME}"
    # 0-1. Three node processes, each with a sink process on one output, measured in turns
    # (round r: selection only, AnchorSet only, the old checkout's AnchorSet only), so the
    # machine's load falls on all three alike.
    others: list[NodeProcess] = []
    try:
        sel_node = NodeProcess(
            ros, manifest, w, args.max_marker_anchors, args.param, OUTPUT_SELECTION, "trajset_sel"
        )
        others.append(sel_node)
        under_test: dict[str, tuple[NodeProcess, str, str]] = {
            "processing_selection_only_ms": (sel_node, "/trajset_sel", OUTPUT_SELECTION),
            "processing_anchor_set_only_ms": (node_proc, target, OUTPUT_ANCHOR_SET),
        }
        if args.old_src:  # the same-run baseline: the earlier checkout's node, same set-up
            old = NodeProcess(
                ros,
                manifest,
                w,
                args.max_marker_anchors,
                args.param,
                name="trajset_old",
                src=args.old_src,
            )
            others.append(old)
            under_test["old_processing_anchor_set_only_ms"] = (
                old,
                "/trajset_old",
                OUTPUT_ANCHOR_SET,
            )
            figures["old_src"] = args.old_src
        for proc, name, output in under_test.values():
            procs.append(spawn("--sink", f"{name}={output}"))
            connect(proc, name, output, map_text)
        per_round: dict[str, list[dict[str, Any]]] = {k: [] for k in under_test}
        for r in range(rounds):
            for key, (proc, _, _) in under_test.items():
                per_round[key].append(measure(proc, warm, w, offset=r * (warm + w)))
        for key, got in per_round.items():
            figures[key] = _pooled(got)
            figures[key + "_rounds"] = [{k: g[k] for k in ("p50", "p99")} for g in got]
            print(f"{key}: {figures[key]}")
        # the selection service round trip, on the selection node
        service_round_trips(sel_node.drv, 20, 10**6, selection=True)
        rtt = service_round_trips(sel_node.drv, args.service_calls, 2 * 10**6, selection=True)
        figures["selection_service_round_trip_ms"] = percentiles_ms(rtt)
        print(
            "service ~/get_anchor_selection round trip (ms): "
            f"{figures['selection_service_round_trip_ms']}"
        )
    except BaseException:
        node_proc.close()
        stop(*procs)
        raise
    finally:
        for other in others:
            other.close()
    figures["selection_sizes"] = selection_sizes(manifest, vector_map)
    print(f"selection sizes (bytes): {figures['selection_sizes']}")
    drv = node_proc.drv
    try:
        # 2. the service round trip.
        service_round_trips(drv, 20, 10**6)
        rtt = service_round_trips(drv, args.service_calls, 2 * 10**6)
        figures["service_round_trip_ms"] = percentiles_ms(rtt)
        print(f"service ~/get_anchor_set round trip (ms): {figures['service_round_trip_ms']}")

        # 3. every output subscribed by a sink process, beside the relay floor of the same.
        if args.skip_all_outputs:
            raise _Done
        relay = spawn(
            "--relay", str(manifest), str(map_path), f"--messages={n}", stdout=subprocess.PIPE
        )
        procs.append(relay)
        procs.append(spawn("--sink", target, "/trajset_floor"))
        node_proc.wait(
            lambda: (
                drv.node.count_subscribers(f"{target}/output/markers") >= 1
                and drv.node.count_subscribers("/trajset_floor/output/markers") >= 1
            ),
            "sink did not subscribe to every output",
        )
        every = ",".join(OUTPUTS)
        node_proc.wait(
            lambda: node_proc.diag and node_proc.diag[-1].get("outputs_active") == every,
            "the node does not see every output subscribed",
        )
        off = 10 * (warm + n)  # stamps of their own (the rounds used 0 ..)
        run(drv, warm, offset=off)
        _, missed = run(drv, n, offset=off + warm)
        all_out = node_proc.latency()
        all_out["missed"] = missed
        figures["processing_all_outputs_ms"] = all_out
        print(f"node process, every output subscribed: processing (ms): {all_out}")
        floor_node = rclpy.create_node("trajset_bench_floor_driver", context=ctx)
        floor = driver(floor_node, "/trajset_floor")
        ros.spin_apart(floor_node)
        wait_matched(floor.pub_track, 1, timeout=60.0)
        node_proc.wait(
            lambda: floor_node.count_publishers("/trajset_floor/output/anchor_set") >= 1,
            "no relay",
        )
        until_answered(floor, "relay")
        run(floor, warm)
        _, floor_missed = run(floor, n, offset=warm)
        relay.terminate()
        assert relay.stdout is not None
        line = next(x for x in relay.stdout if x.startswith("RELAY "))
        figures["floor_processing_all_outputs_ms"] = json.loads(line[len("RELAY ") :])
        figures["floor_missed"] = floor_missed
        fl = figures["floor_processing_all_outputs_ms"]
        figures["all_outputs_p50_over_floor"] = round(all_out["p50"] / fl["p50"], 2)
        print(f"relay floor, same outputs and sink: processing (ms): {fl}")

        # 4. baseline in this process, the sink process subscribed.
        procs.append(spawn("--sink", "/trajset_baseline"))
        base = BaselineNode(ctx, manifest, vector_map, args.max_marker_anchors)
        ros.spin_apart(base)
        base_drv_node = rclpy.create_node("trajset_bench_driver_b", context=ctx)
        base_driver = NodeClient(base_drv_node, "/trajset_baseline", ("scene",), keep=(), depth=100)
        ros.spin_apart(base_drv_node)
        wait_matched(base_driver.pub_track, 1)
        wait_matched(base.pubs["anchor_cloud"], 1, timeout=60.0)
        run(base_driver, 5)
        base.latency.clear()
        run(base_driver, args.baseline_messages, offset=5)
        bproc = percentiles_ms(base.latency)
        figures["baseline_processing_ms"] = bproc
        figures["baseline_note"] = (
            "baseline in the benchmark process, its outputs to a sink process"
        )
        print(f"baseline (shapely + .tolist()) over {len(base.latency)} messages (ms): {bproc}")
        figures["kept_per_pose"] = {
            p[3]: pre["k_kept"]
            for p, pre in zip(POSES, prebuild(manifest, vector_map, 1), strict=True)
        }
    except _Done:
        pass
    finally:
        node_proc.close()
        stop(*procs)
        ros.close()
    figures["targets"] = targets(figures)
    figures["note"] = "2 cores of a shared VM host: noisy; re-run for figures"
    print_figures(figures)


class _Done(Exception):  # noqa: N818 - control flow, not an error
    """The phases asked for are done."""


def targets(figures: dict[str, Any]) -> dict[str, bool]:
    """The issue's targets (issue 24; the AnchorSet-only one against the same-run old node)."""
    sel, sizes = figures["processing_selection_only_ms"], figures["selection_sizes"]
    out = {
        "selection_p50_le_1_5ms": sel["p50"] <= 1.5,
        "selection_p99_le_4ms": sel["p99"] <= 4.0,
        "selection_k5000_le_20kb": max(v["selection_bytes"] for v in sizes["all_kept"].values())
        <= 20 * 1024,
        "selection_service_p50_le_3ms": figures["selection_service_round_trip_ms"]["p50"] <= 3.0,
    }
    old = figures.get("old_processing_anchor_set_only_ms")
    if old is not None:
        new = figures["processing_anchor_set_only_ms"]
        out["anchor_set_only_p50_no_worse_than_old"] = new["p50"] <= old["p50"] * 1.05
    if "all_outputs_p50_over_floor" in figures:
        out["all_outputs_p50_le_1_5x_floor"] = figures["all_outputs_p50_over_floor"] <= 1.5
    return out


if __name__ == "__main__":
    main()
    os._exit(0)  # executor threads are daemons; skip their teardown
