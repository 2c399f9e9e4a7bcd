"""``trajset synth``: write synthetic AV2 motion-forecasting scenarios (docs/synthetic.md)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``synth`` sub-command.

    Args:
        subparsers: the ``argparse`` sub-parsers action of ``trajset``.
    """
    p: argparse.ArgumentParser = subparsers.add_parser(
        "synth",
        help="write synthetic AV2-format motion-forecasting scenarios",
        description=(
            "Write N synthetic AV2 motion-forecasting scenarios (parquet written by av2, local "
            "vector map, synth_meta sidecar with the ground truth) under OUT/<scenario_id>/. "
            "Deterministic per --seed: the same seed gives byte-identical files."
        ),
    )
    p.add_argument("out", type=Path, help="dataset root to write (created)")
    p.add_argument("--scenes", type=int, default=100, help="number of scenarios (default 100)")
    p.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
    p.add_argument(
        "--workers", type=int, default=1, help="worker processes (default 1; 0 = all CPUs)"
    )
    p.add_argument(
        "--start-index", type=int, default=0, help="index of the first scene (extend a dataset)"
    )
    p.add_argument(
        "--writer",
        choices=("av2", "fast"),
        default="av2",
        help=(
            "parquet writer: av2's serialize_argoverse_scenario_parquet (default) or 'fast', "
            "which builds the same DataFrame column-wise and writes the same bytes"
        ),
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``trajset synth``.

    Args:
        args: parsed arguments.

    Returns:
        Exit code 0.
    """
    from trajset_ros.cli.argtypes import CommandLineError, flag_error
    from trajset_ros.core.errors import ArgumentError
    from trajset_ros.core.process_pool import default_workers
    from trajset_ros.synth.dataset import generate_dataset

    if args.seed < 0:
        raise CommandLineError(f"--seed must be >= 0, got {args.seed}")
    if args.start_index < 0:
        raise CommandLineError(f"--start-index must be >= 0, got {args.start_index}")
    workers = default_workers() if args.workers == 0 else args.workers
    t0 = time.perf_counter()
    try:
        summary = generate_dataset(
            args.out,
            args.scenes,
            args.seed,
            workers=workers,
            start_index=args.start_index,
            writer=args.writer,
        )
    except ArgumentError as exc:
        flags = {"num_scenes": "--scenes", "workers": "--workers", "writer": "--writer"}
        raise flag_error(exc, flags) from None
    elapsed = time.perf_counter() - t0
    summary["seconds"] = round(elapsed, 3)
    summary["scenes_per_s"] = round(args.scenes / elapsed, 1) if elapsed > 0 else None
    summary["out"] = str(args.out)
    summary["writer"] = args.writer
    summary["workers"] = workers
    print(json.dumps(summary))
    return 0
