"""A consumer of trajset_node written from docs/node.md alone (rclpy and the messages only).

It publishes an AV2 map on ``/trajset_node/input/vector_map`` (latched), then one focal-track
state (``nav_msgs/Odometry``) on ``/trajset_node/input/focal_track``, and

1. subscribes to ``/trajset_node/output/anchor_set`` and takes the answer whose
   ``header.stamp`` equals the stamp of the Odometry it sent (message_filters-style exact
   stamp matching; message_filters itself is not on PyPI);
2. calls ``/trajset_node/get_anchor_set`` with the same Odometry;
3. compares the two answers: same anchor ids, same xy (M x 60 x 2 float32).

Run (with trajset_node running): ``python examples/anchor_set_consumer.py --map
log_map_archive_X.json --x 100 --y 200 --yaw 0.5``. Prints one JSON line; exit 0 when both
answers agree, 1 when they differ, 2 on a timeout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from trajset_msgs.msg import AnchorSet
from trajset_msgs.srv import GetAnchorSet


def odometry(track_id: str, stamp_ns: int, x: float, y: float, yaw: float) -> Odometry:
    """One focal-track state as docs/node.md describes it (frame map, child frame = track)."""
    msg = Odometry()
    msg.header.frame_id = "map"  # the map_frame parameter
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.child_frame_id = track_id
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    msg.pose.pose.orientation.z = math.sin(yaw / 2.0)
    msg.pose.pose.orientation.w = math.cos(yaw / 2.0)
    return msg


def anchors(msg: AnchorSet) -> np.ndarray:
    """(M, num_steps, 2) float32 of an AnchorSet (xy is row-major anchor, step, x/y)."""
    return np.asarray(msg.xy, dtype=np.float32).reshape(-1, msg.num_steps, 2)


def main() -> int:
    """Publish map and track, match the answer by stamp, call the service, compare."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--node", default="/trajset_node")
    ap.add_argument("--map", required=True, help="AV2 log_map_archive_*.json")
    ap.add_argument("--x", type=float, required=True)
    ap.add_argument("--y", type=float, required=True)
    ap.add_argument("--yaw", type=float, required=True)
    ap.add_argument("--track-id", default="consumer_track")
    ap.add_argument("--timeout", type=float, default=30.0)
    args = ap.parse_args()

    rclpy.init()
    node = rclpy.create_node("anchor_set_consumer")
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    pub_map = node.create_publisher(String, f"{args.node}/input/vector_map", latched)
    pub_track = node.create_publisher(Odometry, f"{args.node}/input/focal_track", 10)
    matched: dict[int, AnchorSet] = {}
    got = threading.Event()
    wanted: set[int] = set()

    def on_anchor_set(msg: AnchorSet) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp in wanted and msg.track_id == args.track_id:  # exact stamp match
            matched[stamp] = msg
            got.set()

    node.create_subscription(AnchorSet, f"{args.node}/output/anchor_set", on_anchor_set, 10)
    client = node.create_client(GetAnchorSet, f"{args.node}/get_anchor_set")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    running = threading.Event()
    running.set()

    def spin() -> None:
        while running.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    deadline = time.monotonic() + args.timeout

    def fail(why: str) -> int:
        print(json.dumps({"ok": False, "error": why}))
        return 2

    if not client.wait_for_service(timeout_sec=args.timeout):
        return fail("no service")
    with open(args.map, encoding="utf-8") as f:
        pub_map.publish(String(data=f.read()))
    # Send a state until a valid answer comes: the node answers "no map" until the map is in.
    stamp = time.time_ns()
    topic: AnchorSet | None = None
    while time.monotonic() < deadline:
        stamp += 1
        wanted.add(stamp)
        got.clear()
        pub_track.publish(odometry(args.track_id, stamp, args.x, args.y, args.yaw))
        got.wait(1.0)
        if stamp in matched and matched[stamp].k_total > 0:  # k_total 0: rejected input
            topic = matched[stamp]
            break
    if topic is None:
        return fail("no valid anchor_set matched by stamp")
    future = client.call_async(
        GetAnchorSet.Request(track=odometry(args.track_id, stamp, args.x, args.y, args.yaw))
    )
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    if not future.done():
        return fail("no service response")
    resp = future.result()
    same = (
        resp.valid
        and list(resp.anchor_set.anchor_ids) == list(topic.anchor_ids)
        and np.array_equal(anchors(resp.anchor_set), anchors(topic))
        and resp.anchor_set.header == topic.header
    )
    print(
        json.dumps(
            {
                "ok": bool(same),
                "stamp": stamp,
                "scene_type": topic.scene_type,
                "set_name": topic.set_name,
                "k_total": topic.k_total,
                "kept": len(topic.anchor_ids),
                "service_valid": resp.valid,
                "service_reason": resp.reason,
                "first_xy": anchors(topic)[0, 0].tolist() if len(topic.anchor_ids) else None,
            }
        )
    )
    running.clear()
    spinner.join()
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
