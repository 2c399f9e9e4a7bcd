"""``trajset av2 ...``: inspect AV2 forecasting data and convert sensor logs (no ROS)."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from trajset_ros.argoverse.sensor_log import ANNOTATIONS_FILE, SensorLogError
from trajset_ros.cli.argtypes import non_negative_float, positive_float, positive_int


def register(subparsers: Any) -> None:
    """Add the ``av2`` command group to the ``trajset`` parser."""
    group = subparsers.add_parser("av2", help="AV2 data: dataset info, sensor-log conversion")
    sub = group.add_subparsers(dest="av2_command", metavar="SUBCOMMAND", required=True)

    info = sub.add_parser(
        "info", help="count scenarios, focal object types and skip reasons under PATH"
    )
    info.add_argument("path", type=Path, help="dataset root, scenario folder or parquet file")
    info.add_argument(
        "--no-map", action="store_true", help="do not parse the maps (faster; misses bad maps)"
    )
    info.add_argument("--json", action="store_true", help="print the counts as one JSON object")
    info.add_argument("--workers", type=positive_int, default=1, help="processes to scan with")
    info.set_defaults(func=cmd_info)

    conv = sub.add_parser(
        "from-sensor-log",
        help="turn an AV2 sensor log into motion-forecasting scenarios (110-frame windows)",
    )
    conv.add_argument(
        "log_dir",
        type=Path,
        help="sensor log folder (annotations.feather, city_SE3_egovehicle.feather, map/) "
        "or a folder of such logs",
    )
    conv.add_argument("out", type=Path, help="output dataset root (one folder per scenario)")
    conv.add_argument(
        "--stride",
        type=positive_int,
        default=10,
        help="frames between windows of a track (default 10)",
    )
    conv.add_argument(
        "--limit", type=positive_int, default=None, help="write at most N scenarios per log"
    )
    conv.add_argument(
        "--map-radius",
        type=positive_float,
        default=None,
        metavar="M",
        help="crop each scenario's map to M metres around the focal and AV paths "
        "(default: the full log map)",
    )
    conv.add_argument(
        "--min-displacement",
        type=non_negative_float,
        default=0.0,
        metavar="M",
        help="keep only windows whose focal track moves at least M metres over the 6 s future",
    )
    conv.add_argument(
        "--split-by-track",
        type=int,
        default=None,
        metavar="SEED",
        help="deal the tracks into seeded halves: windows go to OUT/tuning/ and OUT/reporting/, "
        "the split to OUT/split.json (tune defaults on one part, report on the other)",
    )
    conv.add_argument("--count-only", action="store_true", help="count the windows, write nothing")
    conv.set_defaults(func=cmd_from_sensor_log)


def cmd_info(args: argparse.Namespace) -> int:
    """``trajset av2 info PATH``."""
    from trajset_ros.argoverse.scan import summarize

    summary = summarize(args.path, load_vector_map=not args.no_map, workers=args.workers)
    doc = summary.to_dict()
    if args.json:
        print(json.dumps(doc, sort_keys=True))
        return 0
    print(f"{args.path}: {doc['num_scenarios']} scenarios, {doc['num_kept']} kept")
    for title, key in (("focal object types", "focal_types"), ("cities", "cities")):
        print(f"{title}:")
        for name, n in doc[key].items():
            print(f"  {name:<20} {n}")
    print("skip reasons:" + ("" if doc["skip_reasons"] else " none"))
    for name, n in doc["skip_reasons"].items():
        print(f"  {name:<20} {n}   e.g. {doc['examples'].get(name, '')}")
    return 0


def _log_dirs(path: Path) -> list[Path]:
    if (path / ANNOTATIONS_FILE).is_file():
        return [path]
    logs = sorted(p.parent for p in path.glob(f"*/{ANNOTATIONS_FILE}"))
    if not logs:
        raise SensorLogError(f"{path}: no AV2 sensor log here (expected {ANNOTATIONS_FILE})")
    return logs


def cmd_from_sensor_log(args: argparse.Namespace) -> int:
    """``trajset av2 from-sensor-log LOG_DIR OUT --stride N``."""
    from trajset_ros.argoverse.sensor_convert import convert_sensor_log
    from trajset_ros.argoverse.sensor_log import load_sensor_log
    from trajset_ros.argoverse.sensor_windows import enumerate_windows

    total = 0
    for log_dir in _log_dirs(args.log_dir):
        if args.count_only:
            log = load_sensor_log(log_dir)
            windows = enumerate_windows(log, args.stride)
            doc: dict[str, Any] = {
                "log_id": log.log_id,
                "num_frames": len(log.timestamps_ns),
                "num_tracks": len(log.tracks),
                "num_vehicle_tracks": len({w.track_id for w in windows}),
                "num_windows": len(windows),
                "stride": args.stride,
            }
        else:
            summary = convert_sensor_log(
                log_dir,
                args.out,
                args.stride,
                args.limit,
                args.map_radius,
                args.min_displacement,
                args.split_by_track,
            )
            doc = asdict(summary)
            total += doc["num_written"]
        print(json.dumps(doc, sort_keys=True))
    if not args.count_only:
        print(f"wrote {total} scenarios under {args.out}", file=sys.stderr)
    return 0
