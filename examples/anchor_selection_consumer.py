"""A consumer of trajset_node's compact output, written from docs/node.md alone.

A forecasting model needs which set and which of its anchors are kept; it holds the sets
itself. This consumer

1. takes the served sets once from the latched ``/trajset_node/output/sets``
   (``trajset_msgs/ServedSets``: each set's name, sha256 and K x 60 x 2 actor-frame anchors);
2. publishes an AV2 map (latched) and one focal-track state, and takes the
   ``trajset_msgs/AnchorSelection`` and the ``trajset_msgs/AnchorSet`` whose ``header.stamp``
   equals the Odometry's (exact stamp matching);
3. rebuilds the placed anchors from the selection and the sets (:func:`placed_anchors`: the
   kept rows, placed at the selection's pose with ``X = c * lx - s * ly + x``,
   ``Y = s * lx + c * ly + y`` in float64 per point, stored as float32) and compares them with
   the AnchorSet's ``xy``, bit for bit;
4. calls ``/trajset_node/get_anchor_selection`` with the same Odometry (the same selection).

Run (with trajset_node running): ``python examples/anchor_selection_consumer.py --map
log_map_archive_X.json --x 100 --y 200 --yaw 0.5``. Prints one JSON line; exit 0 when the
rebuilt anchors equal the AnchorSet's, 1 when they differ, 2 on a timeout.
"""

from __future__ import annotations

import argparse
import hashlib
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
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from trajset_msgs.msg import AnchorSelection, AnchorSet, ServedSets
from trajset_msgs.srv import GetAnchorSelection

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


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


def sets_by_name(msg: ServedSets) -> dict[str, tuple[str, np.ndarray]]:
    """Set name -> (sha256, (K, num_steps, 2) float32 actor-frame anchors), digests checked."""
    out = {}
    for s in msg.sets:
        xy = np.asarray(s.xy, dtype=np.float32).reshape(s.k, s.num_steps, 2)
        if hashlib.sha256(xy.tobytes()).hexdigest() != s.sha256:
            raise ValueError(f"set {s.name}: sha256 does not match its anchors")
        out[s.name] = (s.sha256, xy)
    return out


def placed_anchors(sel: AnchorSelection, sets: dict[str, tuple[str, np.ndarray]]) -> np.ndarray:
    """The kept anchors of a selection, in the AnchorSet's frame: (M, num_steps, 2) float32."""
    digest, local = sets[sel.set_name]
    if digest != sel.set_sha256:
        raise ValueError(f"selection of {sel.set_name}: another build of the set")
    kept = local[np.asarray(sel.anchor_ids, dtype=np.int64)]
    if not sel.placed:  # output_frame actor: the stored values
        return kept
    c, s = math.cos(sel.pose.theta), math.sin(sel.pose.theta)
    lx, ly = kept[..., 0].astype(np.float64), kept[..., 1].astype(np.float64)
    out = np.empty_like(kept)
    out[..., 0] = c * lx - s * ly + sel.pose.x
    out[..., 1] = s * lx + c * ly + sel.pose.y
    return out


def main() -> int:
    """Take the sets, send map and track, rebuild the anchors, compare, call the service."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--node", default="/trajset_node")
    ap.add_argument("--map", required=True, help="AV2 log_map_archive_*.json")
    ap.add_argument("--x", type=float, required=True)
    ap.add_argument("--y", type=float, required=True)
    ap.add_argument("--yaw", type=float, required=True)
    ap.add_argument("--track-id", default="selection_consumer")
    ap.add_argument("--timeout", type=float, default=30.0)
    args = ap.parse_args()

    rclpy.init()
    node = rclpy.create_node("anchor_selection_consumer")
    pub_map = node.create_publisher(String, f"{args.node}/input/vector_map", LATCHED)
    pub_track = node.create_publisher(Odometry, f"{args.node}/input/focal_track", 10)
    lock = threading.Lock()
    got: dict[str, dict[int, object]] = {"selection": {}, "anchor_set": {}}
    served: list[ServedSets] = []

    def keep(key: str):
        def cb(msg: AnchorSelection | AnchorSet) -> None:
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if msg.track_id == args.track_id:
                with lock:
                    got[key][stamp] = msg

        return cb

    node.create_subscription(ServedSets, f"{args.node}/output/sets", served.append, LATCHED)
    node.create_subscription(
        AnchorSelection, f"{args.node}/output/anchor_selection", keep("selection"), 10
    )
    node.create_subscription(AnchorSet, f"{args.node}/output/anchor_set", keep("anchor_set"), 10)
    client = node.create_client(GetAnchorSelection, f"{args.node}/get_anchor_selection")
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

    def finish(doc: dict[str, object], code: int) -> int:
        print(json.dumps(doc))
        running.clear()
        spinner.join()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        return code

    if not client.wait_for_service(timeout_sec=args.timeout):
        return finish({"ok": False, "error": "no service"}, 2)
    while not served and time.monotonic() < deadline:
        time.sleep(0.05)
    if not served:
        return finish({"ok": False, "error": "no ServedSets on ~/output/sets"}, 2)
    sets = sets_by_name(served[-1])
    with open(args.map, encoding="utf-8") as f:
        pub_map.publish(String(data=f.read()))
    # Send a state until a valid answer comes: the node answers "no map" until the map is in.
    stamp = time.time_ns()
    pair: tuple[AnchorSelection, AnchorSet] | None = None
    while pair is None and time.monotonic() < deadline:
        stamp += 1
        pub_track.publish(odometry(args.track_id, stamp, args.x, args.y, args.yaw))
        end = min(deadline, time.monotonic() + 1.0)
        while time.monotonic() < end:
            with lock:
                sel, aset = got["selection"].get(stamp), got["anchor_set"].get(stamp)
            if sel is not None and aset is not None:
                if sel.valid:  # type: ignore[attr-defined]
                    pair = (sel, aset)  # type: ignore[assignment]
                break
            time.sleep(0.01)
    if pair is None:
        return finish({"ok": False, "error": "no valid selection matched by stamp"}, 2)
    sel, aset = pair
    rebuilt = placed_anchors(sel, sets)
    xy = np.asarray(aset.xy, dtype=np.float32).reshape(-1, aset.num_steps, 2)
    same = rebuilt.shape == xy.shape and rebuilt.tobytes() == xy.tobytes()
    future = client.call_async(
        GetAnchorSelection.Request(track=odometry(args.track_id, stamp, args.x, args.y, args.yaw))
    )
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    if not future.done():
        return finish({"ok": False, "error": "no service response"}, 2)
    by_service = future.result().selection
    service_same = list(by_service.anchor_ids) == list(sel.anchor_ids) and (
        by_service.set_sha256 == sel.set_sha256
    )
    doc = {
        "ok": bool(same and service_same),
        "bit_identical": bool(same),
        "service_same": bool(service_same),
        "stamp": stamp,
        "scene_type": sel.scene_type,
        "scene_type_id": sel.scene_type_id,
        "set_name": sel.set_name,
        "dac_mode": sel.dac_mode,
        "k_total": sel.k_total,
        "kept": len(sel.anchor_ids),
        "selection_bytes": len(serialize_message(sel)),
        "anchor_set_bytes": len(serialize_message(aset)),
    }
    return finish(doc, 0 if doc["ok"] else 1)


if __name__ == "__main__":
    sys.exit(main())
