"""Bag figures: AV2 -> MCAP conversion rate and replay speed with no message lost.

Conversion: the real fixture scenario copied under N ids (default 400) into a temporary root,
converted by ``convert_many`` with 1 and with 2 worker processes (scenes/s, target >= 100 on
2 cores). Same-run baseline: av2's own ``load_argoverse_scenario_parquet`` alone (the object
loader a converter built on av2 would start from), scenes/s on one process.

Replay: M converted bags (default 20, 98 s of scene time) replayed back to back at ``--rate``
(default 50x) and as fast as possible, reliable QoS, into a subscriber in another process-local
node that counts every focal-track and agents message (lost = published - received). With
``--node`` (default when ``trajset_ros.node`` imports), the same bags go through the node:
``/av2/map`` -> ``/trajset_node/input/vector_map``, ``/av2/focal_track`` ->
``/trajset_node/input/focal_track``, and every input must be answered on ``~/output/scene``.

Usage: ``.venv/bin/python bench/bags.py [--scenes 400] [--replay-bags 20] [--rate 50]``.
The last line is one JSON object with the figures. Timings on a shared 2-core machine are noisy.
"""

from __future__ import annotations

from trajset_ros.ros_env import ensure_local_dds

ensure_local_dds()

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
FIXTURE = REPO.parent / "shared" / "fixtures" / "av2" / "forecasting"


def make_root(root: Path, n: int) -> Path:
    """``n`` copies of the real fixture scenario under distinct ids (hard links if possible)."""
    src = next(FIXTURE.iterdir())
    for k in range(n):
        d = root / f"s{k:05d}"
        d.mkdir(parents=True)
        for f in src.iterdir():
            dst = d / f.name.replace(src.name, f"scene{k:05d}")
            try:
                dst.hardlink_to(f)
            except OSError:
                shutil.copy(f, dst)
    return root


def bench_convert(tmp: Path, n: int, baseline_n: int) -> dict[str, Any]:
    from trajset_ros.ros.bag_convert import collect_scenarios, convert_many

    root = make_root(tmp / "root", n)
    scenarios = collect_scenarios([root])
    out: dict[str, Any] = {"scenes": n}
    for jobs in (1, 2):
        dest = tmp / f"out{jobs}"
        t0 = time.perf_counter()
        results = convert_many(scenarios, dest, jobs=jobs)
        wall = time.perf_counter() - t0
        bad = [r.error for r in results if r.error]
        if bad:
            raise SystemExit(f"conversion failed: {bad[0]}")
        out[f"convert_scenes_per_s_jobs{jobs}"] = round(n / wall, 1)
        print(f"convert {n} scenes, {jobs} process(es): {wall:.2f} s = {n / wall:.1f} scenes/s")
    size = sum(p.stat().st_size for p in (tmp / "out2").iterdir()) / n
    out["bag_kib_per_scene"] = round(size / 1024, 1)
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )

    t0 = time.perf_counter()
    for s in scenarios[:baseline_n]:
        load_argoverse_scenario_parquet(s.parquet_path)
    wall = time.perf_counter() - t0
    out["baseline_av2_loader_scenes_per_s_jobs1"] = round(baseline_n / wall, 1)
    print(f"baseline: av2 load_argoverse_scenario_parquet alone: {baseline_n / wall:.1f} scenes/s")
    return out


def bench_replay(bags: list[Path], rate: float, through_node: bool) -> dict[str, Any]:
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import String

    from trajset_ros.ros.bag_convert import TOPIC_AGENTS, TOPIC_FOCAL, TOPIC_MAP
    from trajset_ros.ros.bag_play import BagPlayer

    ctx = Context()
    rclpy.init(args=[], context=ctx)
    executor = MultiThreadedExecutor(num_threads=2, context=ctx)
    counts = {"focal": 0, "agents": 0, "scene": 0, "valid": 0, "intersection": 0}
    lock = threading.Lock()
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    sink = rclpy.create_node("bench_bag_sink", context=ctx)
    executor.add_node(sink)
    extra: list[Any] = []
    remap: dict[str, str] = {}

    def bump(key: str) -> Any:
        def cb(msg: Any) -> None:
            with lock:
                counts[key] += 1

        return cb

    if through_node:
        from trajset_ros.node import TrajsetNode  # type: ignore[attr-defined]

        node = TrajsetNode(context=ctx)
        executor.add_node(node)
        extra.append(node)
        remap = {
            TOPIC_MAP: "/trajset_node/input/vector_map",
            TOPIC_FOCAL: "/trajset_node/input/focal_track",
        }

        def on_scene(msg: String) -> None:
            doc = json.loads(msg.data)
            with lock:
                counts["scene"] += 1
                counts["valid"] += bool(doc.get("valid", True))
                counts["intersection"] += doc.get("scene_type") == "intersection"

        sink.create_subscription(String, "/trajset_node/output/scene", on_scene, qos)
        topics = [TOPIC_MAP, TOPIC_FOCAL]
    else:
        sink.create_subscription(Odometry, TOPIC_FOCAL, bump("focal"), qos)
        sink.create_subscription(PointCloud2, TOPIC_AGENTS, bump("agents"), qos)
        topics = [TOPIC_MAP, TOPIC_FOCAL, TOPIC_AGENTS]
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    player_node = rclpy.create_node("bench_bag_player", context=ctx)
    player = BagPlayer(
        player_node, bags, rate=rate, topics=topics, remap=remap, wait_for_subscribers=10.0
    )
    stats = player.play()
    published_focal = stats.published[remap.get(TOPIC_FOCAL, TOPIC_FOCAL)]
    key = "scene" if through_node else "focal"
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        with lock:
            done = counts[key] >= published_focal and (
                through_node or counts["agents"] >= stats.published[TOPIC_AGENTS]
            )
        if done:
            break
        time.sleep(0.02)
    with lock:
        got = dict(counts)
    lost = published_focal - got[key]
    if not through_node:
        lost += stats.published[TOPIC_AGENTS] - got["agents"]
    executor.shutdown(timeout_sec=2.0)
    for n in (player_node, sink, *extra):
        n.destroy_node()
    rclpy.shutdown(context=ctx)
    label = "node" if through_node else "relay"
    rate_label = "max" if rate <= 0 else f"{rate:g}x"
    print(
        f"replay {len(bags)} bags ({stats.bag_s:.1f} s of scene time) at {rate_label} into {label}:"
        f" {stats.wall_s:.2f} s wall = {stats.speedup:.1f}x real time,"
        f" published {stats.total}, lost {lost}, answers {got}"
    )
    return {
        f"replay_{label}_{rate_label}_speedup": round(stats.speedup, 1),
        f"replay_{label}_{rate_label}_lost": lost,
        f"replay_{label}_{rate_label}_published": stats.total,
        **({f"replay_{label}_{rate_label}_answers": got} if through_node else {}),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--scenes", type=int, default=400)
    parser.add_argument("--baseline-scenes", type=int, default=40)
    parser.add_argument("--replay-bags", type=int, default=20)
    parser.add_argument("--rate", type=float, default=50.0)
    parser.add_argument("--node", choices=("auto", "yes", "no"), default="auto")
    args = parser.parse_args()
    figures: dict[str, Any] = {"bench": "bags"}
    with tempfile.TemporaryDirectory(prefix="bench_bags_") as tmp_name:
        tmp = Path(tmp_name)
        figures.update(bench_convert(tmp, args.scenes, args.baseline_scenes))
        bags = sorted((tmp / "out2").glob("*.mcap"))[: args.replay_bags]
        for rate in (args.rate, 0.0):
            figures.update(bench_replay(bags, rate, through_node=False))
        use_node = args.node == "yes"
        if args.node == "auto":
            try:
                import trajset_ros.node  # noqa: F401

                use_node = True
            except Exception as exc:  # not merged yet, or it cannot start here
                print(f"node replay skipped: {exc!r}")
        if use_node:
            for rate in (args.rate, 0.0):
                figures.update(bench_replay(bags, rate, through_node=True))
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
