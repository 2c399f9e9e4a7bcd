"""``trajset classify``: Algorithm 1 on AV2 scenarios, and its agreement with the ground truth.

``trajset classify PATH... [--json]`` prints one line per scenario (scenario id, scene type,
source lane, goal lanes, ground-truth label, reason). ``trajset classify --eval ROOT`` prints a
confusion matrix and the agreement of every setting, and the share of unknown tags.
``trajset classify PATH --plot OUT.png`` also draws each scenario as the paper's Figure 2
(four panels a scene: drivable regions, lane nodes and the source node, reachable lanes and
the tag, the scene with the actors' tracks; past green, future red); several scenarios are
rows of one figure, four a page (``OUT.png``, ``OUT_2.png``, ...).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import orjson

from trajset_ros.argoverse.scenarios import ScenarioFiles
from trajset_ros.classify.evaluation import (
    DEFAULT_EVAL_SETTINGS,
    ScenarioClassification,
    classify_many,
    evaluate,
    resolve_settings,
    scenarios_from_paths,
)
from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.cli.argtypes import non_negative_float, positive_int
from trajset_ros.cli.classifier_args import add_classifier_args, classifier_settings


def register(subparsers: Any) -> None:
    """Add the ``classify`` sub-command."""
    p = subparsers.add_parser(
        "classify",
        help="tag AV2 scenarios as intersection / non-intersection (Algorithm 1)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("paths", nargs="*", metavar="PATH", help="scenario root, folder or parquet")
    p.add_argument("--eval", metavar="ROOT", nargs="+", help="evaluate every setting on ROOT")
    p.add_argument("--json", action="store_true", help="JSON output (one object per line)")
    p.add_argument("--settings", help="--eval: comma-separated presets (default: all)")
    p.add_argument(
        "--min-displacement",
        type=non_negative_float,
        metavar="M",
        help="--eval: also report scenes whose focal track moves >= M metres over the future",
    )
    p.add_argument(
        "--limit", type=positive_int, help="use only the first N scenarios (sorted by path)"
    )
    p.add_argument("--jobs", type=positive_int, default=1, help="worker processes (default 1)")
    p.add_argument(
        "--plot",
        type=Path,
        metavar="OUT.png",
        help="draw the scenarios as the paper's Figure 2, a row of four panels each, four rows "
        "a page (OUT.png, OUT_2.png, ...)",
    )
    add_classifier_args(p)
    p.set_defaults(func=run)


def _line(rec: ScenarioClassification, setting: str) -> str:
    truth = "-" if rec.truth is None else str(rec.truth)
    if rec.skip_reason is not None:
        return (
            f"{rec.scenario_id}  scene=skipped  source=-  goals=-  truth={truth}  "
            f"reason={rec.skip_reason}: {rec.error}"
        )
    r = rec.results[setting]
    goals = ",".join(str(g) for g in r.goal_lanes) or "-"
    source = "-" if r.source_lane is None else str(r.source_lane)
    return (
        f"{rec.scenario_id}  scene={r.scene_type}  source={source}  goals={goals}  "
        f"truth={truth}  reason={r.reason or '-'}"
    )


def run(args: argparse.Namespace) -> int:
    """Run ``trajset classify``."""
    if args.eval:
        return _run_eval(args)
    if not args.paths:
        print("trajset classify: give PATH... or --eval ROOT", file=sys.stderr)
        return 2
    settings = {args.setting: classifier_settings(args)}
    scenarios = scenarios_from_paths(args.paths)[: args.limit]
    if args.plot is not None:
        return _run_plot(scenarios, settings[args.setting], args.plot)
    for rec in classify_many(scenarios, settings, jobs=args.jobs):
        if args.json:
            sys.stdout.write(orjson.dumps(rec.to_dict(args.setting)).decode() + "\n")
        else:
            sys.stdout.write(_line(rec, args.setting) + "\n")
    return 0


def _run_plot(scenarios: list[ScenarioFiles], settings: ClassifierSettings, out: Path) -> int:
    """Draw each scenario (Figure 2); one line per file written or scenario not drawn."""
    from trajset_ros.report.figure2 import (
        SCENES_PER_FIGURE,
        PlotError,
        draw_figure2,
        page_paths,
        scene_drawing,
    )

    if not scenarios:
        print("trajset classify --plot: no scenario found under the PATHs given", file=sys.stderr)
        return 2
    if out.suffix.lower() != ".png":
        print(f"trajset classify --plot: {out}: expected a .png file name", file=sys.stderr)
        return 2
    failed = 0
    scenes = []
    for files in scenarios:
        try:
            scenes.append(scene_drawing(files, settings))
        except PlotError as e:
            print(f"trajset classify --plot: {e}", file=sys.stderr)
            failed += 1
    # Several scenes in one figure, one row each, SCENES_PER_FIGURE to a page.
    for i, path in enumerate(page_paths(out, len(scenes)) if scenes else []):
        page = scenes[i * SCENES_PER_FIGURE : (i + 1) * SCENES_PER_FIGURE]
        try:
            written = draw_figure2(page, path)
        except OSError as e:
            print(f"trajset classify --plot: {path}: cannot write: {e.strerror}", file=sys.stderr)
            return 1
        for scene in page:
            print(f"{scene.scenario_id}  scene={scene.result.scene_type}  plot={written}")
    return 1 if failed else 0


def _run_eval(args: argparse.Namespace) -> int:
    names = args.settings.split(",") if args.settings else list(DEFAULT_EVAL_SETTINGS)
    settings = resolve_settings(n.strip() for n in names)
    scenarios = scenarios_from_paths(args.eval)[: args.limit]
    records = list(classify_many(scenarios, settings, jobs=args.jobs))
    report = evaluate(records, settings)
    moving = None
    if args.min_displacement is not None:
        moving = evaluate(records, settings, min_displacement_m=args.min_displacement)
    if args.json:
        doc = report.to_dict()
        if moving is not None:
            doc["moving"] = {"min_displacement_m": args.min_displacement, **moving.to_dict()}
        sys.stdout.write(orjson.dumps(doc).decode() + "\n")
        return 0
    print(
        f"{report.num_evaluated} of {report.num_scenarios} scenarios evaluated "
        f"({report.truth_positive} enter an intersection); skipped: {report.skipped or 'none'}"
    )
    if report.synth_checked:
        print(
            f"synthetic sidecar label equals the map-computed ground truth on "
            f"{report.synth_agree} of {report.synth_checked} scenes"
        )
    print("T = ground truth (true future enters an intersection lane polygon); ? = unknown tag")
    print(report.table())
    print(f"best setting: {report.best_setting()}")
    if moving is not None:
        print(
            f"\nscenes whose focal track moves >= {args.min_displacement} m over the future: "
            f"{moving.num_evaluated}"
        )
        print(moving.table())
        print(f"best setting: {moving.best_setting()}")
    return 0
