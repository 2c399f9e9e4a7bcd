"""``trajset demo``: the main job on the embedded default (in `apps/demo_pipeline.py`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from trajset_ros.cli.argtypes import existing_dir, positive_int


def _run(args: argparse.Namespace) -> int:
    from trajset_ros.apps.demo_pipeline import DemoConfig, run_demo
    from trajset_ros.core.resources import fixtures_root

    fixtures = args.fixtures or fixtures_root()
    summary = run_demo(
        DemoConfig(
            out=args.out,
            scenes=args.scenes,
            sizes=tuple(args.sizes),
            seed=args.seed,
            workers=args.workers,
            fixtures=fixtures,
            dac_scenes=args.dac_scenes,
        )
    )
    last = summary["node"]["last"]
    return 0 if last.get("valid") else 1


def register(sub: Any) -> None:
    """Add ``trajset demo``."""
    p = sub.add_parser(
        "demo",
        help="build sets on synthetic + real AV2 scenes, replay a bag through the node",
        description=(
            "The main job on the embedded default: synthetic AV2 scenes plus the real fixture "
            "(when ../shared/fixtures/av2 or TRAJSET_AV2_FIXTURES exists) -> sets, report, "
            "a bag replayed through trajset_node, PNG pictures."
        ),
    )
    p.add_argument("--out", type=Path, default=Path("demo_out"))
    p.add_argument(
        "--scenes", type=positive_int, default=3000, help="synthetic scenes (default 3000)"
    )
    p.add_argument(
        "--sizes",
        type=positive_int,
        nargs="+",
        default=[100, 250],
        help="set sizes (default 100 250: at K=250 the speed clusters of 3,000 scenes hold "
        "sets of their own)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=positive_int, default=2)
    p.add_argument("--dac-scenes", type=positive_int, default=100)
    p.add_argument("--fixtures", type=existing_dir, default=None, help="AV2 fixture folder")
    p.set_defaults(func=_run)
