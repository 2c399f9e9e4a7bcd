"""``trajset choose``: each cluster's served sampler chosen on tuning windows (docs/evaluate.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from trajset_ros.cli.argtypes import CommandLineError
from trajset_ros.core.process_pool import default_workers
from trajset_ros.evaluate.choice_table import format_choice


def register(subparsers: Any) -> None:
    """Add ``choose`` to the ``trajset`` command line."""
    p = subparsers.add_parser(
        "choose",
        help="choose the set each cluster serves by its figures on tuning windows",
        description=(
            "Score every sampler's sets of the served size K on the tuning windows in DATA, "
            "as `trajset evaluate` scores the served set (the node's classifier and pruning, "
            "minADE_K and miss@2m), and serve per cluster the sampler ranked best there; the "
            "manifest records the choice and its figures. Without this step the builder's "
            "fixed rank serves."
        ),
    )
    p.add_argument("data", nargs="+", type=Path, metavar="DATA", help="tuning AV2 roots or bags")
    p.add_argument("--manifest", type=Path, required=True, metavar="SETS/manifest.json")
    p.add_argument(
        "--workers", type=int, default=1, help="worker processes (0: every core; default 1)"
    )
    p.add_argument(
        "--min-windows",
        type=int,
        default=5,
        metavar="N",
        help="fewest tuning windows of a cluster to choose on (fewer: the fixed rank; default 5)",
    )
    p.add_argument(
        "--allow-in-sample",
        action="store_true",
        help="choose on windows the build used (recorded as in-sample)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap over tracks")
    p.add_argument(
        "--no-evidence",
        action="store_true",
        help="serve the leader even inside the bootstrap noise (ablation; default: the fixed "
        "rank stays unless the leader's paired minADE gain is significant)",
    )
    p.add_argument("--dry-run", action="store_true", help="print the choice, keep the manifest")
    p.set_defaults(func=run_choose)


def run_choose(args: argparse.Namespace) -> int:
    """Run ``trajset choose``."""
    from trajset_ros.cli.evaluate import scene_refs
    from trajset_ros.evaluate.choose import choose

    if args.workers < 0:
        raise CommandLineError(f"--workers: expected >= 0, got {args.workers}")
    if args.min_windows < 1:
        raise CommandLineError(f"--min-windows: expected >= 1, got {args.min_windows}")
    refs, bags = scene_refs(list(args.data))
    if bags:
        from trajset_ros.apps.bag_scenes import bag_scene_refs

        bag_refs, _ = bag_scene_refs(bags)
        refs.extend(bag_refs)
    record = choose(
        args.manifest,
        refs,
        workers=default_workers() if args.workers == 0 else args.workers,
        min_windows=args.min_windows,
        allow_in_sample=args.allow_in_sample,
        write=not args.dry_run,
        seed=args.seed,
        evidence=not args.no_evidence,
    )
    print(format_choice(record))
    for key, doc in record["by_key"].items():
        print(f"trajset choose: {key}: {doc['set']}", file=sys.stderr)
    if not args.dry_run:
        print(f"trajset choose: wrote {args.manifest}", file=sys.stderr)
    return 0
