"""``trajset bag``: AV2 scenes as rosbag2 MCAP files (from-av2, play, record, info).

rclpy is imported inside the command functions, after :func:`use_user_dds` (the user's DDS
environment, SPEC 8; only an unset discovery range defaults to LOCALHOST). ``play`` and
``record`` honour ``--ros-args`` (remaps, parameters, log levels) for their node.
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

from trajset_ros.bag.flushing import DEFAULT_FLUSH_INTERVAL_S
from trajset_ros.bag.writer import COMPRESSIONS, refuse_non_regular
from trajset_ros.cli.argtypes import (
    CommandLineError,
    non_negative_float,
    positive_float,
    positive_int,
)
from trajset_ros.ros.env import use_user_dds

DEFAULT_CLOCK_HZ = 40.0
"""``bag play --clock`` without a value: ``ros2 bag play --clock``'s 40 Hz."""


def register(subparsers: Any) -> None:
    """Add ``bag from-av2|play|record|info``."""
    bag = subparsers.add_parser("bag", help="AV2 scenes as rosbag2 MCAP: convert, play, record")
    sub = bag.add_subparsers(dest="bag_command", metavar="BAG_COMMAND", required=True)

    p = sub.add_parser("from-av2", help="convert AV2 scenarios into one MCAP file each")
    p.add_argument("inputs", nargs="+", type=Path, help="scenario folders or dataset roots")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--jobs", type=positive_int, default=None, help="worker processes (default: CPUs)"
    )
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
    p.add_argument(
        "--rate",
        type=non_negative_float,
        default=1.0,
        help="rate factor (0: as fast as possible)",
    )
    p.add_argument("--loop", action="store_true")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics")
    p.add_argument(
        "--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish FROM on topic TO"
    )
    p.add_argument(
        "--wait-for-subscribers",
        type=non_negative_float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for every topic to have a subscriber",
    )
    p.add_argument(
        "--latch-delay",
        type=non_negative_float,
        default=None,
        metavar="S",
        help="pause S seconds after each bag's latched messages (let the node load the map); "
        "default: wait until they are acknowledged, then 0.5 s (0: no pause, as rosbag2)",
    )
    p.add_argument(
        "--clock",
        type=positive_float,
        nargs="?",
        const=DEFAULT_CLOCK_HZ,
        default=None,
        metavar="HZ",
        help=f"publish /clock (bag time) at HZ (default {DEFAULT_CLOCK_HZ:g}), for use_sim_time",
    )
    p.add_argument(
        "--verify", action="store_true", help="read every bag whole (CRCs, counts) before playing"
    )
    p.set_defaults(func=cmd_play, takes_ros_args=True)

    p = sub.add_parser("record", help="record live topics into one MCAP file")
    p.add_argument("topics", nargs="+")
    p.add_argument("--out", type=Path, required=True, help="output .mcap file")
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing --out file when done"
    )
    p.add_argument("--duration", type=positive_float, default=None, help="stop after S seconds")
    p.add_argument("--max-messages", type=positive_int, default=None, help="stop after N messages")
    p.add_argument("--compression", choices=tuple(COMPRESSIONS), default="zstd")
    p.add_argument(
        "--flush-interval",
        type=positive_float,
        default=DEFAULT_FLUSH_INTERVAL_S,
        metavar="S",
        help="write the file as it goes, at most S seconds apart (a kill loses at most S s; "
        f"default {DEFAULT_FLUSH_INTERVAL_S:g})",
    )
    p.add_argument(
        "--use-sim-time",
        action="store_true",
        help="stamp messages with the ROS clock (/clock), as ros2 bag record --use-sim-time",
    )
    p.set_defaults(func=cmd_record, takes_ros_args=True)

    p = sub.add_parser("info", help="validate a bag and list its topics, types and counts")
    p.add_argument("bag", type=Path)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--verify",
        action="store_true",
        help="read the whole bag (every chunk CRC, counts against the statistics)",
    )
    p.set_defaults(func=cmd_info)


def cmd_from_av2(args: argparse.Namespace) -> int:
    """Convert; exit 0 if every scenario converted, 1 if some failed, 2 on bad input."""
    use_user_dds()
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
            raise CommandLineError(f"--remap {item!r}: expected FROM:=TO")
        out[src] = dst
    return out


def _init_rclpy(args: argparse.Namespace) -> None:
    """``rclpy.init`` with the command's ``--ros-args``; a bad one is a usage error."""
    import rclpy

    try:
        rclpy.init(args=["trajset", *getattr(args, "ros_args", [])])
    except Exception as exc:  # rclpy's RCLError: "Couldn't parse remap rule ..."
        first = str(exc).split(", at ")[0]
        raise CommandLineError(f"--ros-args {' '.join(args.ros_args[1:])!r}: {first}") from None


def check_record_out(out: Path, overwrite: bool) -> None:
    """Refuse an ``--out`` that cannot take the recording, before recording starts.

    Raises:
        ValueError: a folder, anything but a regular file (a device, a FIFO: never replaced,
            even with ``overwrite``), or an existing file without ``overwrite``.
    """
    if out.is_dir():
        raise CommandLineError(f"--out {out}: is a folder; give the .mcap file to write")
    try:
        refuse_non_regular(out)
    except OSError as exc:
        raise CommandLineError(f"--out {out}: {exc.strerror}") from None
    if out.exists() and not overwrite:
        raise CommandLineError(f"--out {out}: exists (pass --overwrite to replace it)")
    if out.parent.exists() and not out.parent.is_dir():
        raise CommandLineError(f"--out {out}: {out.parent} is not a folder")


def cmd_play(args: argparse.Namespace) -> int:
    """Play bags; prints the counts."""
    use_user_dds()
    import rclpy

    from trajset_ros.ros.bag.play import BagPlayer

    remap = _parse_remap(args.remap)
    _init_rclpy(args)
    node = rclpy.create_node(
        "trajset_bag_player", automatically_declare_parameters_from_overrides=True
    )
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
            clock_hz=args.clock,
            verify=args.verify,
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
    use_user_dds()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from trajset_ros.ros.bag.record import BagRecorder

    check_record_out(args.out, args.overwrite)
    _init_rclpy(args)
    overrides = [Parameter("use_sim_time", value=True)] if args.use_sim_time else []  # type: ignore[no-untyped-call]
    node = rclpy.create_node(
        "trajset_bag_recorder",
        automatically_declare_parameters_from_overrides=True,
        parameter_overrides=overrides,
    )
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        recorder = BagRecorder(
            node,
            args.topics,
            args.out,
            compression=args.compression,
            flush_interval_s=args.flush_interval,
            use_sim_time=args.use_sim_time,
        )
    except BaseException:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()  # type: ignore[no-untyped-call]
        if rclpy.ok():  # type: ignore[attr-defined]
            rclpy.shutdown()
        raise
    for kept in recorder.writer.stale_kept:
        print(f"trajset bag record: kept an interrupted recording as {kept}", file=sys.stderr)
    try:
        t_end = time.monotonic() + args.duration if args.duration is not None else None
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
            if t_end is not None and time.monotonic() >= t_end:
                break
            if args.max_messages is not None and sum(recorder.counts.values()) >= args.max_messages:
                break
            if recorder.flush_error is not None:
                break
        if recorder.flush_error is not None:  # a full disk: keep what was written, say so
            err = recorder.flush_error
            partial = recorder.keep_partial()
            where = f"; the recording so far is kept as {partial}" if partial else ""
            raise OSError(err.errno, f"{err.strerror or err}{where}", err.filename)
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
    from trajset_ros.bag.info import format_info
    from trajset_ros.ros.bag.installed import bag_info

    desc = bag_info(args.bag, verify=args.verify)
    print(json.dumps(desc, indent=2) if args.json else format_info(desc))
    return 0
