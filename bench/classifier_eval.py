"""Agreement of Algorithm 1 with the ground-truth label, per setting, at scale.

Sources (any combination; each gets its own table):
- ``--synth N``: N synthetic AV2 scenes made by ``trajset synth OUT --scenes N --seed S``
  (branch ``synth``) in a temporary folder (or ``--keep DIR``);
- ``--sensor-log``: the windows converted from the real fixture sensor log by
  ``trajset av2 from-sensor-log`` (branch ``data``), reported, not tuned to;
- ``--root DIR``: any AV2 forecasting root (e.g. the real training set).

Usage: .venv/bin/python bench/classifier_eval.py --synth 2000 --sensor-log [--map-radius 50]
       [--jobs 2] [--keep DIR]
The last line printed is a JSON object with every figure.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import orjson

from trajset_ros.classify.evaluation import (
    DEFAULT_EVAL_SETTINGS,
    EvalReport,
    classify_many,
    evaluate,
    resolve_settings,
    scenarios_from_paths,
)
from trajset_ros.core.resources import fixtures_root

ROOT = Path(__file__).resolve().parents[1]
MOVING_M = 2.0
SENSOR_LOG = fixtures_root() / "sensor"


def trajset(*args: str) -> None:
    cmd = [sys.executable, "-m", "trajset_ros.cli", *args]
    print("$ trajset " + " ".join(args), flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def run_eval(name: str, root: Path, names: list[str], jobs: int, limit: int | None) -> Any:
    settings = resolve_settings(names)
    scenarios = scenarios_from_paths([root])[:limit]
    t0 = time.perf_counter()
    records = list(classify_many(scenarios, settings, jobs=jobs))
    report: EvalReport = evaluate(records, settings)
    dt = time.perf_counter() - t0
    moving = evaluate(records, settings, min_displacement_m=MOVING_M)
    print(f"\n## {name}: {root}")
    print(
        f"{report.num_evaluated} of {report.num_scenarios} scenarios evaluated "
        f"({report.truth_positive} enter an intersection), skipped {report.skipped or 'none'}, "
        f"{dt:.1f} s ({report.num_scenarios / dt:.0f} scenarios/s incl. I/O, {jobs} job(s))"
    )
    if report.synth_checked:
        print(f"sidecar label == map ground truth: {report.synth_agree}/{report.synth_checked}")
    print(report.table())
    print(f"best: {report.best_setting()}")
    print(f"\nmoving scenes (focal moves >= {MOVING_M} m over the future): {moving.num_evaluated}")
    print(moving.table())
    out = report.to_dict()
    out["moving"] = moving.to_dict()
    out["seconds"] = round(dt, 2)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--synth", type=int, default=0, help="number of synthetic scenes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sensor-log", action="store_true", help="the fixture sensor-log windows")
    ap.add_argument("--stride", type=int, default=10, help="sensor-log window stride")
    ap.add_argument(
        "--map-radius",
        type=float,
        action="append",
        default=[],
        help="also evaluate sensor-log windows with maps cropped to M metres (repeatable)",
    )
    ap.add_argument("--root", type=Path, action="append", default=[], help="an AV2 root")
    ap.add_argument("--keep", type=Path, help="make data here instead of a temp folder")
    ap.add_argument("--settings", default=",".join(DEFAULT_EVAL_SETTINGS))
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--limit", type=int)
    args = ap.parse_args()
    names = [n.strip() for n in args.settings.split(",")]
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="trajset_clf_eval_") as tmp:
        work = args.keep or Path(tmp)
        if args.synth:
            out = work / f"synth_{args.synth}_seed{args.seed}"
            if not out.exists():
                trajset("synth", str(out), "--scenes", str(args.synth), "--seed", str(args.seed))
            results["synth"] = run_eval("synthetic", out, names, args.jobs, args.limit)
        if args.sensor_log:
            logs = sorted(p for p in SENSOR_LOG.glob("*") if p.is_dir())
            if not logs:
                print(f"no sensor log under {SENSOR_LOG}", file=sys.stderr)
                return 1
            for radius in [None, *args.map_radius]:
                tag = "full_map" if radius is None else f"map_radius_{radius:g}m"
                out = work / f"sensor_windows_stride{args.stride}_{tag}"
                if not out.exists():
                    extra = [] if radius is None else ["--map-radius", f"{radius:g}"]
                    trajset(
                        "av2",
                        "from-sensor-log",
                        str(logs[0]),
                        str(out),
                        "--stride",
                        str(args.stride),
                        *extra,
                    )
                key = "sensor_log" if radius is None else f"sensor_log_{tag}"
                results[key] = run_eval(f"sensor-log windows ({tag})", out, names, args.jobs, None)
        for root in args.root:
            results[str(root)] = run_eval("root", root, names, args.jobs, args.limit)
    if not results:
        ap.error("give --synth N, --sensor-log or --root DIR")
    summary = {
        "benchmark": "classifier_eval",
        "target_agreement": 0.95,
        "best": {
            k: {
                "setting": v["best_setting"],
                "agreement": v["settings"][v["best_setting"]]["agreement"]
                if v["best_setting"]
                else None,
                "paper_agreement": v["settings"].get("paper", {}).get("agreement"),
            }
            for k, v in results.items()
        },
        "results": results,
    }
    print(orjson.dumps(summary).decode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
