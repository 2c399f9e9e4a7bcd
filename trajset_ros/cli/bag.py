"""``trajset bag``: AV2 scenes as rosbag2 MCAP files (from-av2, play, record, info).

rclpy is imported inside the command functions, after :func:`ensure_local_dds`.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from trajset_ros.ros.bag.writer import COMPRESSIONS
from trajset_ros.ros.env import ensure_local_dds


def register(subparsers: Any) -> None:
    """Add ``bag from-av2|play|record|info``."""
    bag = subparsers.add_parser("bag", help="AV2 scenes as rosbag2 MCAP: convert, play, record")
    sub = bag.add_subparsers(dest="bag_command", metavar="BAG_COMMAND", required=True)

    p = sub.add_parser("from-av2", help="convert AV2 scenarios into one MCAP file each")
    p.add_argument("inputs", nargs="+", type=Path, help="scenario folders or dataset roots")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: CPUs)")
    p.add_argument("--compression", choices=tuple(COMPRESSIONS), default="zstd")
    p.add_argument(
        "--bag-dirs",
        action="store_true",
        help="write rosbag2 bag folders (<id>/metadata.yaml + <id>/<id>_0.mcap)",
    )
    p.add_argument(
        "--fsync", action="store_true", help="fsync every file before its rename (durable)"
    )
    p.set_defaults(func=cmd_from_av2)

    p = sub.add_parser("play", help="publish bags into live topics with their recorded QoS")
    p.add_argument("bags", nargs="+", type=Path)
    p.add_argument("--rate", type=float, default=1.0, help="rate factor (0: as fast as possible)")
    p.add_argument("--loop", action="store_true")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics")
    p.add_argument(
        "--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish FROM on topic TO"
    )
    p.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for every topic to have a subscriber",
    )
    p.add_argument(
        "--latch-delay",
        type=float,
        default=0.0,
        metavar="S",
        help="pause S seconds after each bag's latched messages (let the node load the map)",
    )
    p.set_defaults(func=cmd_play)

    p = sub.add_parser("record", help="record live topics into one MCAP file")
    p.add_argument("topics", nargs="+")
    p.add_argument("--out", type=Path, required=True, help="output .mcap file")
    p.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    p.add_argument("--max-messages", type=int, default=None, help="stop after N messages")
    p.add_argument("--compression", choices=tuple(COMPRESSIONS), default="zstd")
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("info", help="validate a bag and list its topics, types and counts")
    p.add_argument("bag", type=Path)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_info)


def cmd_from_av2(args: argparse.Namespace) -> int:
    """Convert; exit 0 if every scenario converted, 1 if some failed, 2 on bad input."""
    ensure_local_dds()
    from trajset_ros.ros.bag.convert import collect_scenarios, convert_many

    scenarios = collect_scenarios(args.inputs)
    step = max(1, len(scenarios) // 20)

    def progress(done: int, total: int) -> None:
        if total >= 100 and (done % step == 0 or done == total):
            print(f"converted {done}/{total}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    results = convert_many(
        scenarios,
        args.out,
        jobs=args.jobs,
        compression=args.compression,
        bag_dir=args.bag_dirs,
        fsync=args.fsync,
        progress=progress,
    )
    wall = time.perf_counter() - t0
    failed = [r for r in results if r.error is not None]
    for r in failed:
        print(f"trajset bag from-av2: error: {r.error}", file=sys.stderr)
    ok = len(results) - len(failed)
    print(f"wrote {ok} bag(s) to {args.out} in {wall:.2f} s ({ok / max(wall, 1e-9):.1f} scenes/s)")
    if failed:
        print(f"{len(failed)} scenario(s) failed", file=sys.stderr)
        return 1
    return 0


def _parse_remap(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        src, sep, dst = item.partition(":=")
        if not sep or not src or not dst:
            raise ValueError(f"--remap {item!r}: expected FROM:=TO")
        out[src] = dst
    return out


def cmd_play(args: argparse.Namespace) -> int:
    """Play bags; prints the counts."""
    ensure_local_dds()
    import rclpy

    from trajset_ros.ros.bag.play import BagPlayer

    remap = _parse_remap(args.remap)
    rclpy.init(args=[])
    node = rclpy.create_node("trajset_bag_player")
    try:
        player = BagPlayer(
            node,
            args.bags,
            rate=args.rate,
            loop=args.loop,
            topics=args.topics,
            remap=remap,
            wait_for_subscribers=args.wait_for_subscribers,
            latch_delay=args.latch_delay,
        )
        signal.signal(signal.SIGINT, lambda *_: player.stop())
        stats = player.play()
        print(
            json.dumps(
                {
                    "published": stats.published,
                    "wall_s": round(stats.wall_s, 3),
                    "bag_s": round(stats.bag_s, 3),
                }
            )
        )
        return 0
    finally:
        node.destroy_node()  # type: ignore[no-untyped-call]
        if rclpy.ok():  # type: ignore[attr-defined]
            rclpy.shutdown()


def cmd_record(args: argparse.Namespace) -> int:
    """Record until SIGINT, ``--duration`` or ``--max-messages``."""
    ensure_local_dds()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from trajset_ros.ros.bag.record import BagRecorder

    rclpy.init(args=[])
    node = rclpy.create_node("trajset_bag_recorder")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    recorder = BagRecorder(node, args.topics, args.out, compression=args.compression)
    try:
        t_end = time.monotonic() + args.duration if args.duration is not None else None
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
            if t_end is not None and time.monotonic() >= t_end:
                break
            if args.max_messages is not None and sum(recorder.counts.values()) >= args.max_messages:
                break
        path = recorder.stop()
        report = {
            "path": str(path),
            "counts": recorder.counts,
            "missing": recorder.missing,
            "errors": recorder.errors,
        }
        print(json.dumps(report))
        return 1 if recorder.errors else 0
    except BaseException:
        recorder.abort()
        raise
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()  # type: ignore[no-untyped-call]
        if rclpy.ok():  # type: ignore[attr-defined]
            rclpy.shutdown()


def cmd_info(args: argparse.Namespace) -> int:
    """Validate and describe one bag."""
    from trajset_ros.ros.bag.info import bag_info, format_info

    desc = bag_info(args.bag)
    print(json.dumps(desc, indent=2) if args.json else format_info(desc))
    return 0
