"""Soak: 10 tracks at 10 Hz into one trajset_node process for 60 s; no missed response, RSS.

The node runs as its own process (``python -m trajset_ros.node`` with config/trajset_node.yaml
as shipped, three 5,000-anchor sets, DAC on the real fixture map). This process publishes the
map, then every 100 ms one odometry per track (10 tracks on vehicle lanes of the map, moving
along them), and subscribes to ``~/output/scene`` and ``~/output/anchor_cloud``. A response is
missed when its scene or (for a valid answer) its cloud never arrives. The node's resident
memory is sampled each second; growth is measured from the end of the first 10% of the run
(after warm-up) to the end. Baseline in the same run: the node's RSS before the first track.
A reliable KEEP_LAST writer holds up to ``output_depth`` samples of a few MB each per topic,
which is resident memory: the deeper the queue, the higher (and the later reached) the
plateau (``--param output_depth:=30`` shows it).

Run: ``.venv/bin/python bench/soak.py`` (``--seconds 20`` for a shorter run; ``--param
NAME:=VALUE`` overrides a node parameter). Last line: JSON.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _figures import print_figures

sys.path.insert(0, str(Path(__file__).resolve().parent))

from trajset_ros.ros.env import ensure_local_dds

ensure_local_dds()

import numpy as np  # noqa: E402
import psutil  # noqa: E402
import rclpy  # noqa: E402
from node_bench_common import (  # noqa: E402
    REPO_ROOT,
    build_manifest,
    percentiles_ms,
    require_fixture_map,
)
from rclpy.context import Context  # noqa: E402

from trajset_ros.argoverse.vector_map import VectorMap  # noqa: E402
from trajset_ros.ros.client import NodeClient, node_command, stop_process  # noqa: E402
from trajset_ros.ros.harness import RosContext  # noqa: E402
from trajset_ros.ros.topics import OUTPUT_CLOUD, OUTPUT_SCENE  # noqa: E402

TARGET = "/trajset_node"


def lane_tracks(vector_map: VectorMap, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` tracks, each a densified centerline (points, headings) of a vehicle lane."""
    out = []
    for lane_id in sorted(vector_map.vehicle_lanes())[:n]:
        c = vector_map.lanes[lane_id].centerline
        seg = np.linalg.norm(np.diff(c, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        fine = np.linspace(0.0, s[-1], max(2, int(s[-1] / 0.5)))
        pts = np.column_stack([np.interp(fine, s, c[:, 0]), np.interp(fine, s, c[:, 1])])
        d = np.gradient(pts, axis=0)
        out.append((pts, np.arctan2(d[:, 1], d[:, 0])))
    return out


def driver(ctx: Context) -> NodeClient:
    """Publishes the map and the tracks; times the scene and the cloud of every answer.

    The cloud is taken serialized (as a C++ consumer would take it, without building a Python
    object per message): every byte is delivered, the stamp is read from the CDR.
    """
    node = rclpy.create_node("trajset_soak_driver", context=ctx)
    return NodeClient(
        node,
        TARGET,
        (OUTPUT_SCENE, OUTPUT_CLOUD),
        raw=(OUTPUT_CLOUD,),
        keep=(OUTPUT_SCENE,),
        depth=500,
        track_depth=200,
        diagnostics=True,
    )


def send(drv: NodeClient, track: str, xy: np.ndarray, yaw: float, stamp_ns: int) -> None:
    drv.send_track(track, stamp_ns, float(xy[0]), float(xy[1]), float(yaw), vx=5.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--tracks", type=int, default=10)
    ap.add_argument("--rate-hz", type=float, default=10.0)
    ap.add_argument("--anchors", type=int, default=5000)
    ap.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="a node parameter over config/trajset_node.yaml (repeatable; none by default: "
        "the shipped configuration is what is soaked)",
    )
    args = ap.parse_args()
    map_path = require_fixture_map()
    vector_map = VectorMap.from_file(map_path)
    tmp = Path(tempfile.mkdtemp(prefix="trajset_soak_"))
    manifest = build_manifest(tmp, args.anchors)
    cmd = node_command(
        f"manifest_path:={manifest}",
        *args.param,
        args=("--params-file", str(REPO_ROOT / "config" / "trajset_node.yaml")),
    )
    node_proc = subprocess.Popen(cmd, env=dict(os.environ))
    ps = psutil.Process(node_proc.pid)
    ros = RosContext()
    drv = driver(ros.context)
    ros.add(drv.node)
    figures: dict[str, Any] = {"tracks": args.tracks, "rate_hz": args.rate_hz}
    try:
        deadline = time.monotonic() + 60.0
        assert drv.pub_track is not None
        while drv.pub_track.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        rss_idle = ps.memory_info().rss
        drv.send_map(map_path.read_text())
        tracks = lane_tracks(vector_map, args.tracks)
        # Wait until the map is in force: a probe is answered as valid.
        probe = 1
        while time.monotonic() < deadline:
            send(drv, "probe", tracks[0][0][len(tracks[0][0]) // 2], tracks[0][1][0], probe)
            time.sleep(0.2)
            doc = drv.scene("probe", probe)
            if doc is not None and doc["valid"]:
                break
            probe += 1
        period = 1.0 / args.rate_hz
        ticks = int(args.seconds * args.rate_hz)
        rss: list[tuple[float, int]] = []
        sent: list[tuple[str, int]] = []
        t0 = time.monotonic()
        next_rss = t0
        for tick in range(ticks):
            target = t0 + tick * period
            delay = target - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            for k, (pts, yaws) in enumerate(tracks):
                j = tick % len(pts)
                stamp = 10_000_000_000 + tick * 100_000_000 + k
                send(drv, f"track{k}", pts[j], yaws[j], stamp)
                sent.append((f"track{k}", stamp))
            if time.monotonic() >= next_rss:
                rss.append((time.monotonic() - t0, ps.memory_info().rss))
                next_rss += 1.0
        wall = time.monotonic() - t0
        drain = time.monotonic() + 5.0
        while time.monotonic() < drain:
            if drv.count(OUTPUT_SCENE) >= len(sent) + probe:
                break
            time.sleep(0.1)
        time.sleep(0.5)
        rss.append((time.monotonic() - t0, ps.memory_info().rss))
        scenes = drv.scene_index()
        with drv.lock:
            cloud_stamps = drv.arrived[OUTPUT_CLOUD]
            t_scene = drv.arrived[OUTPUT_SCENE]
            answered = [scenes.get(key) for key in sent]
            missed_scene = sum(1 for a in answered if a is None)
            valid = [(key, a) for key, a in zip(sent, answered, strict=True) if a and a["valid"]]
            missed_cloud = sum(1 for key, _ in valid if key[1] not in cloud_stamps)
            t_ok = [(s - 10_000_000_000) // 100_000_000 for _, s in sent]
            missed_ticks = sorted(
                {t for (key, t) in zip(sent, t_ok, strict=True) if key not in scenes}
                | {t for (key, t) in zip(sent, t_ok, strict=True) if key[1] not in cloud_stamps}
            )
            lat = [a["latency_ms"] / 1e3 for a in answered if a is not None]
            e2e = [t_scene[s] - drv.sent[s] for _, s in sent if s in t_scene]
            types: dict[str, int] = {}
            for a in answered:
                if a is not None:
                    key = a["scene_type"] if a["valid"] else f"rejected:{a['reason']}"
                    types[key] = types.get(key, 0) + 1
        diag = drv.diagnostic_values(timeout=5.0)
        figures["node_dropped"] = {k: int(v) for k, v in diag.items() if k.startswith("dropped")}
        # answered in the subscription callback (direct) / by the answering thread (queued)
        figures["node_answered"] = {
            k: int(v) for k, v in diag.items() if k in ("answered.direct", "answered.queued")
        }
        warm_i = max(1, len(rss) // 10)
        rss_start, rss_end = rss[warm_i][1], rss[-1][1]
        figures.update(
            {
                "seconds": round(wall, 1),
                "sent": len(sent),
                "achieved_rate_msgs_per_s": round(len(sent) / wall, 1),
                "missed_scene": missed_scene,
                "missed_cloud": missed_cloud,
                "missed_at_ticks": missed_ticks[:20],
                "answers_by_type": types,
                "node_latency_ms": percentiles_ms(lat),
                "publish_to_scene_ms": percentiles_ms(e2e),
                "rss_idle_mb": round(rss_idle / 2**20, 1),
                "rss_after_warmup_mb": round(rss_start / 2**20, 1),
                "rss_end_mb": round(rss_end / 2**20, 1),
                "rss_max_mb": round(max(r for _, r in rss) / 2**20, 1),
                "rss_growth_pct": round(100.0 * (rss_end - rss_start) / rss_start, 2),
                "rss_series_mb": [round(r / 2**20) for _, r in rss[:: max(1, len(rss) // 12)]],
                "note": "2 cores of a shared VM host: noisy",
            }
        )
        figures["target_no_missed"] = missed_scene == 0 and missed_cloud == 0
        # States DDS reported lost before the node took them (the message-lost event).
        figures["node_lost"] = int(diag.get("lost", "0"))
        counted = figures["node_dropped"]["dropped"] + figures["node_lost"]
        # Every missed answer is a state the node dropped or DDS lost, counted either way.
        figures["missed_all_counted"] = missed_scene == counted
        # Missed and not counted by the node (a defect, never expected): lost uncounted.
        figures["lost_uncounted"] = missed_scene - counted
        figures["target_rss_growth_lt_5pct"] = figures["rss_growth_pct"] < 5.0
        for k, v in figures.items():
            print(f"{k}: {v}")
    finally:
        stop_process(node_proc)
        ros.close()
    print_figures(figures)


if __name__ == "__main__":
    main()
    os._exit(0)
