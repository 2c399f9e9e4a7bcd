"""Shared pieces of the node benchmarks: set artifacts, the fixture map, poses on it."""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Final

REPO_ROOT: Final[Path] = Path(__file__).resolve().parents[1]
FIXTURES: Final[Path] = Path(
    os.environ.get("TRAJSET_AV2_FIXTURES", REPO_ROOT.parent / "shared" / "fixtures" / "av2")
)
SCENARIO_ID: Final[str] = "0a1e6f0a-1817-4a98-b02e-db8c9327d151"
MAP_PATH: Final[Path] = (
    FIXTURES / "forecasting" / SCENARIO_ID / f"log_map_archive_{SCENARIO_ID}.json"
)
# (x, y, yaw, expected scene type) on the real fixture map.
POSES: Final[tuple[tuple[float, float, float, str], ...]] = (
    (-421.92, 1445.48, 1.4896, "intersection"),  # the real focal track at t=49
    (-420.35, 1482.49, 1.5334, "non_intersection"),  # lane 205119357
    (-421.92, 1445.48, 1.4896 - math.pi, "unknown"),  # against the traffic: fallback set
)


def require_fixture_map() -> Path:
    """The real fixture map, or exit with a clear message."""
    if not MAP_PATH.is_file():
        sys.exit(f"fixture map not found: {MAP_PATH} (set TRAJSET_AV2_FIXTURES)")
    return MAP_PATH


def build_manifest(root: Path, k: int, seed: int = 0) -> Path:
    """Three sets of ``k`` vehicle-like futures (motion_profiles) and their manifest."""
    from trajset_ros.sets.artifacts import save_set, write_manifest
    from trajset_ros.testing.motion_profiles import generate_futures

    sets = {}
    for i, cluster in enumerate(("intersection", "non_intersection", "all")):
        name = f"{cluster}_bench_k{k}"
        sets[name] = save_set(
            root / f"{name}.npz",
            generate_futures(k, seed=seed + i),
            {"cluster": cluster, "sampler": "random", "seed": seed + i, "params": {}},
        )
    serve = {
        "intersection": f"intersection_bench_k{k}",
        "non_intersection": f"non_intersection_bench_k{k}",
        "unknown": f"all_bench_k{k}",
    }
    return write_manifest(root, sets, serve, {"source": "motion_profiles (benchmark)"})


def percentiles_ms(seconds: list[float]) -> dict[str, float]:
    """p50 / p90 / p99 / max / mean in milliseconds."""
    import numpy as np

    a = np.asarray(seconds, dtype=np.float64) * 1e3
    if a.size == 0:
        return {}
    p50, p90, p99 = np.percentile(a, [50, 90, 99])
    return {
        "p50": round(float(p50), 3),
        "p90": round(float(p90), 3),
        "p99": round(float(p99), 3),
        "max": round(float(a.max()), 3),
        "mean": round(float(a.mean()), 3),
        "n": int(a.size),
    }
