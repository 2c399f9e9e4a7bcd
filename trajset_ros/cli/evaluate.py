"""``trajset evaluate``: the served anchors scored on unseen scenes (docs/evaluate.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from trajset_ros.cli.argtypes import CommandLineError, flag_error
from trajset_ros.cli.classifier_args import add_classifier_args, classifier_settings
from trajset_ros.core.process_pool import default_workers
from trajset_ros.dac.raster import DEFAULT_RESOLUTION_M
from trajset_ros.evaluate.scenes import SceneRef, av2_scene_refs
from trajset_ros.serve.settings import (
    DEFAULT_DAC_MARGIN_M,
    DEFAULT_DAC_MIN_KEPT,
    DEFAULT_DAC_OFF_ROAD_UNPRUNED,
    DEFAULT_DAC_OWN_RADIUS_M,
)

BAG_SUFFIX = ".mcap"


def register(subparsers: Any) -> None:
    """Add ``evaluate`` to the ``trajset`` command line."""
    p = subparsers.add_parser(
        "evaluate",
        help="score the served, pruned anchors on unseen scenes against the true future",
        description=(
            "For every scene in DATA (AV2 scenario roots, or MCAP bags from `trajset bag "
            "from-av2`), ask the serving core for the set at t=49 and score it against the true "
            "future t=50..109 (minADE_K, minFDE_K, miss at 1/2/4 m, kept count), with the "
            "baselines of the same run, grouped by scene type and speed, with bootstrap 95% "
            "intervals. Scenes the sets were built from are refused (--allow-in-sample)."
        ),
    )
    p.add_argument("data", nargs="+", type=Path, metavar="DATA", help="AV2 root or bag")
    p.add_argument("--manifest", type=Path, required=True, metavar="SETS/manifest.json")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--workers", type=int, default=1, help="worker processes (0: every core; default 1)"
    )
    p.add_argument("--seed", type=int, default=0, help="equal_count subsets and bootstrap")
    p.add_argument(
        "--allow-in-sample",
        action="store_true",
        help="evaluate scenes the build used (or of unknown provenance), marked in every output",
    )
    p.add_argument(
        "--through-node",
        action="store_true",
        help="also replay the bags into a live trajset_node and check its answers",
    )
    p.add_argument("--dac-resolution", type=float, default=DEFAULT_RESOLUTION_M, metavar="M")
    p.add_argument(
        "--dac-margin",
        type=float,
        default=DEFAULT_DAC_MARGIN_M,
        metavar="M",
        help=f"dac.margin_m of the serving core (default: the node's, {DEFAULT_DAC_MARGIN_M:g})",
    )
    p.add_argument(
        "--dac-min-kept",
        type=int,
        default=DEFAULT_DAC_MIN_KEPT,
        metavar="N",
        help=f"dac.min_kept of the serving core (default: the node's, {DEFAULT_DAC_MIN_KEPT})",
    )
    p.add_argument(
        "--dac-off-road",
        choices=("unpruned", "pruned"),
        default="unpruned" if DEFAULT_DAC_OFF_ROAD_UNPRUNED else "pruned",
        help="an agent off the drivable area is served every anchor (unpruned) or pruned like "
        "any other (dac.off_road_unpruned; default: the node's)",
    )
    p.add_argument(
        "--dac-own-radius",
        type=float,
        default=DEFAULT_DAC_OWN_RADIUS_M,
        metavar="M",
        help="dac.own_radius_m of the serving core: anchors that stay this close to the agent "
        f"are kept (default: the node's, {DEFAULT_DAC_OWN_RADIUS_M:g})",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_classifier_args(p)
    p.set_defaults(func=run_evaluate)


def scene_refs(paths: list[Path]) -> tuple[list[SceneRef], list[Path]]:
    """The AV2 scenes and the bags named by DATA.

    Raises:
        ScenarioError: a path that holds neither scenarios nor bags (names it).
    """
    from trajset_ros.argoverse.scenarios import SCENARIO_GLOB, ScenarioError

    refs: list[SceneRef] = []
    bags: list[Path] = []
    for p in paths:
        if p.is_file() and p.suffix == BAG_SUFFIX:
            bags.append(p)
            continue
        found_bags = sorted(p.rglob(f"*{BAG_SUFFIX}")) if p.is_dir() else []
        has_scenes = p.is_file() or (p.is_dir() and any(p.glob(SCENARIO_GLOB)))
        if found_bags:
            bags.extend(found_bags)
        if has_scenes or not found_bags:
            try:
                refs.extend(av2_scene_refs([p]))
            except ScenarioError:
                if not found_bags:
                    raise ScenarioError(
                        f"{p}: holds no AV2 scenario (scenario_*.parquet) and no bag (*.mcap)"
                    ) from None
    return refs, bags


def run_evaluate(args: argparse.Namespace) -> int:
    """Run ``trajset evaluate``."""
    from trajset_ros.classify.settings import ClassifierSettings
    from trajset_ros.evaluate.outputs import format_table, overall_rows, write_outputs
    from trajset_ros.evaluate.run import EvalConfig, evaluate_scenes
    from trajset_ros.serve.settings import ServiceSettings, ServiceSettingsError

    if args.workers < 0:
        raise CommandLineError(f"--workers: expected >= 0, got {args.workers}")
    try:
        settings = ServiceSettings(
            classifier=classifier_settings(args),
            raster_resolution_m=args.dac_resolution,
            dac_margin_m=args.dac_margin,
            dac_min_kept=args.dac_min_kept,
            dac_off_road_unpruned=args.dac_off_road == "unpruned",
            dac_own_radius_m=args.dac_own_radius,
        )
    except ServiceSettingsError as exc:
        flags = {
            "raster_resolution_m": "--dac-resolution",
            "dac_margin_m": "--dac-margin",
            "dac_min_kept": "--dac-min-kept",
            "dac_own_radius_m": "--dac-own-radius",
        }
        raise flag_error(exc, flags) from None
    refs, bags = scene_refs(list(args.data))
    if args.through_node:
        if refs:
            raise CommandLineError(
                f"--through-node: replays bags only; {refs[0].path} is an AV2 scenario "
                "(convert it with `trajset bag from-av2`)"
            )
        if settings != ServiceSettings(classifier=ClassifierSettings()):
            raise CommandLineError(
                "--through-node: the node runs its default settings; drop the classifier, "
                "--dac-resolution, --dac-margin and --dac-min-kept flags to compare its answers"
            )
    extra_skips: dict[str, list[str]] = {}
    if bags:
        from trajset_ros.apps.bag_scenes import bag_scene_refs

        bag_refs, bad = bag_scene_refs(bags)
        refs.extend(bag_refs)
        for reason, message in bad:
            extra_skips.setdefault(reason, []).append(message)
    cfg = EvalConfig(
        manifest=args.manifest,
        settings=settings,
        seed=args.seed,
        workers=default_workers() if args.workers == 0 else args.workers,
        allow_in_sample=args.allow_in_sample,
        progress=not args.no_progress,
        keep_ids=args.through_node,
    )
    result = evaluate_scenes(cfg, refs)
    for reason, messages in extra_skips.items():
        result.skipped[reason] = result.skipped.get(reason, 0) + len(messages)
        result.skip_examples.setdefault(reason, messages[0])
        result.scenes_total += len(messages)
    extra: dict[str, Any] | None = None
    if args.through_node:
        from trajset_ros.apps.replay_evaluation import compare_through_node

        extra = compare_through_node(cfg.manifest, result, refs)
    manifest = str(args.manifest)
    written = write_outputs(result, args.out, manifest, extra)
    print(format_table(overall_rows(result)))
    for reason, n in result.skipped.items():
        print(
            f"trajset evaluate: skipped {n} scene(s): {reason} "
            f"(first: {result.skip_examples[reason]})",
            file=sys.stderr,
        )
    for path in written:
        print(path, file=sys.stderr)
    if not result.records:
        print("trajset evaluate: error: no scene could be scored", file=sys.stderr)
        return 1
    if extra is not None and extra.get("id_mismatches"):
        return 1
    return 0
