"""Bulk-load rate of AV2 scenarios: the fast path against av2's object loader, same run.

Fast path: ``load_focal_track`` (pyarrow, only the focal columns) + ``VectorMap.from_file``
(orjson). Baseline: av2's ``load_argoverse_scenario_parquet`` + ``ArgoverseStaticMap.from_json``.
Inputs: the real fixture scenario read ``--repeat`` times, ``--windows`` real scenarios written
from the fixture sensor log (about 100 tracks each, the log's full city map) and ``--synth``
synthetic scenes (``trajset synth``). The last line is one JSON object with the figures.

    .venv/bin/python bench/load.py [--repeat 200] [--windows 100] [--synth 100]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from _figures import print_figures

from trajset_ros.core.resources import fixtures_root

REPO = Path(__file__).resolve().parents[1]
FIXTURES = fixtures_root()


def rate(fn: Callable[[Any], object], items: Sequence[Any], min_s: float = 0.5) -> float:
    """Items per second over at least ``min_s`` seconds (whole passes)."""
    fn(items[0])  # warm: imports, page cache
    n, t0 = 0, time.perf_counter()
    while True:
        for it in items:
            fn(it)
        n += len(items)
        dt = time.perf_counter() - t0
        if dt >= min_s:
            return n / dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200, help="reads of the fixture scenario")
    ap.add_argument("--windows", type=int, default=100, help="scenarios written from the log")
    ap.add_argument("--synth", type=int, default=100, help="synthetic scenes (trajset synth)")
    ap.add_argument("--min-seconds", type=float, default=1.0, help="time per measurement")
    args = ap.parse_args()

    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from av2.map.map_api import ArgoverseStaticMap

    from trajset_ros.argoverse.forecasting_map import forecasting_map_bytes
    from trajset_ros.argoverse.scenarios import ScenarioFiles, find_scenarios, load_focal_track
    from trajset_ros.argoverse.sensor_convert import write_window
    from trajset_ros.argoverse.sensor_log import load_sensor_log
    from trajset_ros.argoverse.sensor_windows import enumerate_windows
    from trajset_ros.argoverse.vector_map import VectorMap

    fixture = find_scenarios(FIXTURES / "forecasting")[0]
    log_dir = next((FIXTURES / "sensor").iterdir())

    def fast_focal(f: ScenarioFiles) -> object:
        return load_focal_track(f)

    def fast_both(f: ScenarioFiles) -> object:
        return load_focal_track(f), VectorMap.from_file(f.map_path)

    def av2_focal(f: ScenarioFiles) -> object:
        return load_argoverse_scenario_parquet(f.parquet_path)

    def av2_both(f: ScenarioFiles) -> object:
        return load_argoverse_scenario_parquet(f.parquet_path), ArgoverseStaticMap.from_json(
            f.map_path
        )

    results: dict[str, Any] = {
        "bench": "load",
        "machine": f"{os.cpu_count()} cores, Python {platform.python_version()}",
        "note": "2 shared cores, other jobs running: timings are noisy",
    }
    with tempfile.TemporaryDirectory(prefix="trajset-bench-load-") as tmp:
        log = load_sensor_log(log_dir)
        windows = enumerate_windows(log, stride=1)
        step = max(1, len(windows) // max(args.windows, 1))
        picks = windows[::step][: args.windows]
        map_bytes = forecasting_map_bytes(log)
        t0 = time.perf_counter()
        written = [write_window(log, w, Path(tmp), map_bytes) for w in picks]
        results["log_windows_written_per_s"] = round(len(written) / (time.perf_counter() - t0), 1)
        sets = {"fixture": [fixture] * args.repeat, "sensor_log_windows": written}
        try:
            from trajset_ros.synth import generate_dataset
        except ImportError:  # the synth branch is not merged
            generate_dataset = None
        if generate_dataset is not None and args.synth > 0:
            generate_dataset(Path(tmp) / "synth", args.synth, seed=0, workers=1)
            sets["synthetic"] = find_scenarios(Path(tmp) / "synth")
        for name, items in sets.items():
            row: dict[str, float] = {}
            for label, fn in (
                ("fast_focal", fast_focal),
                ("av2_scenario", av2_focal),
                ("fast_focal_and_map", fast_both),
                ("av2_scenario_and_map", av2_both),
            ):
                row[f"{label}_scenes_per_s"] = round(rate(fn, items, args.min_seconds), 1)
            row["speedup_focal"] = round(
                row["fast_focal_scenes_per_s"] / row["av2_scenario_scenes_per_s"], 1
            )
            row["speedup_focal_and_map"] = round(
                row["fast_focal_and_map_scenes_per_s"] / row["av2_scenario_and_map_scenes_per_s"],
                1,
            )
            row["num_scenes"] = len(items)
            results[name] = row
            print(f"{name} ({len(items)} scenes):")
            for k, v in row.items():
                print(f"  {k:<40} {v}")
    print_figures(results, sort_keys=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
