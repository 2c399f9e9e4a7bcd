"""Bag figures: AV2 -> MCAP conversion rate and replay speed with no message lost.

Conversion: the real fixture scenario copied under N ids (default 400) into a temporary root,
converted by ``convert_many`` with 1 and with 2 worker processes (scenes/s, target >= 100 on
2 cores). Same-run baseline: av2's own ``load_argoverse_scenario_parquet`` alone (the object
loader a converter built on av2 would start from), scenes/s on one process.

Replay: M converted bags (default 20, 98 s of scene time) replayed back to back at ``--rate``
(default 50x) and as fast as possible, reliable QoS, into a subscriber node in the same process
that counts every focal-track and agents message (lost = published - received). With
``--node`` (default when ``trajset_ros.ros.node`` imports), the same bags go through trajset_node
(sets of 1000 motion-profile futures per cluster, the paper's smallest; input queue depth
2000): ``/av2/map`` -> ``/trajset_node/input/vector_map``, ``/av2/focal_track`` ->
``/trajset_node/input/focal_track``; every input is answered on ``~/output/scene`` or dropped
and counted by the node (``dropped`` on /diagnostics: a waiting state superseded by a newer
state of its track, the latest per track wins, or pushed out of a full queue). Reported apart:
superseded (counted) = the node's ``dropped``; lost = inputs - answers - superseded (never
answered and not counted: a defect). A warm-up replay of one bag first lets the node compile its
kernels on the first map (not counted); the bags are copies of one scene, so the node always
has the right map. Figures: the player's pace (bag time / publishing wall time) and end to end
(bag time / time from the first message to the last answer received).

Usage: ``.venv/bin/python bench/bags.py [--scenes 400] [--replay-bags 20] [--rate 50]``.
The last line is one JSON object with the figures. Timings on a shared 2-core machine are noisy.
"""

from __future__ import annotations

from _figures import print_figures

from trajset_ros.core.resources import fixtures_root
from trajset_ros.ros.env import ensure_local_dds

ensure_local_dds()

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/

REPO = Path(__file__).resolve().parents[1]
FIXTURE = fixtures_root() / "forecasting"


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


def _cpu_seconds() -> float:
    """CPU time of this process and its finished children (the pool's workers)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def bench_convert(tmp: Path, n: int, baseline_n: int) -> dict[str, Any]:
    from trajset_ros.ros.bag.convert import collect_scenarios, convert_many

    root = make_root(tmp / "root", n)
    scenarios = collect_scenarios([root])
    out: dict[str, Any] = {"scenes": n}
    for jobs in (1, 2):
        dest = tmp / f"out{jobs}"
        t0 = time.perf_counter()
        cpu0 = _cpu_seconds()
        results = convert_many(scenarios, dest, jobs=jobs)
        wall = time.perf_counter() - t0
        cpu = _cpu_seconds() - cpu0
        out[f"convert_cpu_ms_per_scene_jobs{jobs}"] = round(cpu / n * 1e3, 2)
        bad = [r.error for r in results if r.error]
        if bad:
            raise SystemExit(f"conversion failed: {bad[0]}")
        out[f"convert_scenes_per_s_jobs{jobs}"] = round(n / wall, 1)
        print(
            f"convert {n} scenes, {jobs} process(es): {wall:.2f} s = {n / wall:.1f} scenes/s;"
            f" CPU {cpu / n * 1e3:.2f} ms a scene (2 idle cores: {2 * n / cpu:.0f} scenes/s)"
        )
    out["convert_scenes_per_s_2_idle_cores"] = round(2e3 / out["convert_cpu_ms_per_scene_jobs2"])
    size = sum(p.stat().st_size for p in (tmp / "out2").iterdir()) / n
    out["bag_kib_per_scene"] = round(size / 1024, 1)
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )

    t0 = time.perf_counter()
    cpu0 = _cpu_seconds()
    for s in scenarios[:baseline_n]:
        load_argoverse_scenario_parquet(s.parquet_path)
    wall = time.perf_counter() - t0
    cpu = _cpu_seconds() - cpu0
    out["baseline_av2_loader_scenes_per_s_jobs1"] = round(baseline_n / wall, 1)
    out["baseline_av2_loader_cpu_ms_per_scene"] = round(cpu / baseline_n * 1e3, 2)
    print(
        f"baseline: av2 load_argoverse_scenario_parquet alone: {baseline_n / wall:.1f} scenes/s;"
        f" CPU {cpu / baseline_n * 1e3:.2f} ms a scene"
    )
    return out


def make_manifest(root: Path, k: int = 1000) -> Path:
    """Sets of ``k`` vehicle-like futures per cluster (motion profiles) and their manifest."""
    from support.motion_profiles import generate_futures

    from trajset_ros.sets.artifacts import save_set, write_manifest

    sets = {}
    for i, cluster in enumerate(("intersection", "non_intersection", "all")):
        name = f"{cluster}_random_k{k}"
        sets[name] = save_set(
            root / f"{name}.npz",
            generate_futures(k, seed=11 + i),
            {"cluster": cluster, "sampler": "random", "seed": 11 + i, "params": {}},
        )
    serve = {
        "intersection": f"intersection_random_k{k}",
        "non_intersection": f"non_intersection_random_k{k}",
        "unknown": f"all_random_k{k}",
    }
    return write_manifest(root, sets, serve, {"source": "motion_profiles (bench)"})


def bench_replay(
    bags: list[Path],
    rate: float,
    through_node: bool,
    manifest: Path | None = None,
    input_depth: int = 2000,
    node_process: bool = True,
) -> dict[str, Any]:
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import String

    from trajset_ros.bag.scene_topics import TOPIC_AGENTS, TOPIC_FOCAL, TOPIC_MAP
    from trajset_ros.ros.bag.play import BagPlayer
    from trajset_ros.ros.client import node_command
    from trajset_ros.ros.harness import RosContext

    ros = RosContext()
    counts = {"focal": 0, "agents": 0, "scene": 0, "valid": 0, "intersection": 0}
    last_answer = [0.0]
    lock = threading.Lock()
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    sink = ros.node("bench_bag_sink")
    remap: dict[str, str] = {}
    diag: list[tuple[float, dict[str, str]]] = []  # the node's /diagnostics values

    def bump(key: str) -> Any:
        def cb(msg: Any) -> None:
            with lock:
                counts[key] += 1
                last_answer[0] = time.monotonic()

        return cb

    def fresh_dropped() -> int:
        """The node's ``dropped`` from a /diagnostics status published after this call."""
        after = time.monotonic() + 0.05
        deadline = after + 5.0
        while time.monotonic() < deadline:
            with lock:
                if diag and diag[-1][0] > after:
                    return int(diag[-1][1].get("dropped", "0"))
            time.sleep(0.05)
        raise RuntimeError("no /diagnostics status from trajset_node")

    warm_dropped = 0
    proc: subprocess.Popen[bytes] | None = None
    if through_node and node_process:  # trajset_node as a process of its own (as deployed)
        proc = subprocess.Popen(
            node_command(f"manifest_path:={manifest}", f"input_depth:={input_depth}"),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    elif through_node:
        from rclpy.parameter import Parameter

        from trajset_ros.ros.node import TrajsetNode

        node = TrajsetNode(
            context=ros.context,
            parameter_overrides=[
                Parameter("manifest_path", value=str(manifest)),
                # Deep enough for the whole replay: reliable delivery then loses nothing even
                # where the node answers slower than the replay's pace.
                Parameter("input_depth", value=input_depth),
            ],
        )
        # Its own executor, as main() runs it: in one MultiThreadedExecutor with the sink the
        # rclpy executor answers only ~7 track states/s (measured 2026-12-15; the node alone in
        # a MultiThreadedExecutor answers 1,000 in 2.8 s).
        ros.spin_apart(node)
    if through_node:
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
                last_answer[0] = time.monotonic()

        sink.create_subscription(String, "/trajset_node/output/scene", on_scene, qos)

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                if st.hardware_id == "/trajset_node":
                    with lock:
                        diag.append((time.monotonic(), {kv.key: kv.value for kv in st.values}))

        sink.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
        topics = [TOPIC_MAP, TOPIC_FOCAL]
    else:
        sink.create_subscription(Odometry, TOPIC_FOCAL, bump("focal"), qos)
        sink.create_subscription(PointCloud2, TOPIC_AGENTS, bump("agents"), qos)
        topics = [TOPIC_MAP, TOPIC_FOCAL, TOPIC_AGENTS]
    player_node = ros.node("bench_bag_player")
    player = BagPlayer(
        player_node,
        bags,
        rate=rate,
        topics=topics,
        remap=remap,
        wait_for_subscribers=10.0,
    )
    if through_node:  # warm-up (the node's first map build compiles its kernels): not counted
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not (
            sink.count_publishers("/trajset_node/output/scene") > 0
            and sink.count_subscribers("/trajset_node/input/focal_track") > 0
        ):
            time.sleep(0.05)
        time.sleep(0.3)
        warm = BagPlayer(
            player_node,
            bags[:1],
            rate=0.0,
            topics=topics,
            remap=remap,
            latch_delay=2.0,
            wait_for_subscribers=30.0,
        )
        warm.play()
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and counts["scene"] < 50:
            time.sleep(0.02)
        time.sleep(0.2)
        warm_dropped = fresh_dropped()
        with lock:
            for k in counts:
                counts[k] = 0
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
    e2e_s = last_answer[0] - stats.start_monotonic - stats.paused_s
    # Inputs the node dropped and counted (superseded or overflowed).
    counted = fresh_dropped() - warm_dropped if through_node else 0
    lost = published_focal - got[key] - counted
    if not through_node:
        lost += stats.published[TOPIC_AGENTS] - got["agents"]
    if proc is not None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    ros.close()
    label = ("node_process" if node_process else "node") if through_node else "relay"
    rate_label = "max" if rate <= 0 else f"{rate:g}x"
    print(
        f"replay {len(bags)} bags ({stats.bag_s:.1f} s of scene time) at {rate_label} into {label}:"
        f" {stats.wall_s - stats.paused_s:.2f} s wall (+{stats.paused_s:.1f} s map pauses)"
        f" = {stats.speedup:.1f}x real time,"
        f" published {stats.total}, lost {lost}, superseded (counted) {counted}, answers {got};"
        f" last answer after {e2e_s:.2f} s = {stats.bag_s / e2e_s:.1f}x real time end to end"
    )
    return {
        f"replay_{label}_{rate_label}_speedup": round(stats.speedup, 1),
        f"replay_{label}_{rate_label}_e2e_speedup": round(stats.bag_s / e2e_s, 1),
        f"replay_{label}_{rate_label}_lost": lost,
        **({f"replay_{label}_{rate_label}_superseded_counted": counted} if through_node else {}),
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
    parser.add_argument("--only", choices=("all", "convert", "replay"), default="all")
    args = parser.parse_args()
    figures: dict[str, Any] = {"bench": "bags"}
    with tempfile.TemporaryDirectory(prefix="bench_bags_") as tmp_name:
        tmp = Path(tmp_name)
        n = args.scenes if args.only != "replay" else args.replay_bags
        conv = bench_convert(tmp, n, args.baseline_scenes if args.only != "replay" else 1)
        if args.only != "replay":
            figures.update(conv)
        if args.only == "convert":
            print_figures(figures)
            return 0
        bags = sorted((tmp / "out2").glob("*.mcap"))[: args.replay_bags]
        for rate in (args.rate, 0.0):
            figures.update(bench_replay(bags, rate, through_node=False))
        use_node = args.node == "yes"
        if args.node == "auto":
            try:
                import trajset_ros.ros.node  # noqa: F401

                use_node = True
            except Exception as exc:  # not merged yet, or it cannot start here
                print(f"node replay skipped: {exc!r}")
        if use_node:
            manifest = make_manifest(tmp / "sets")
            for in_process in (False, True):
                for rate in (args.rate, 0.0):
                    figures.update(
                        bench_replay(
                            bags, rate, True, manifest=manifest, node_process=not in_process
                        )
                    )
    print_figures(figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
