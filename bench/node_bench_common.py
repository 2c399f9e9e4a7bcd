"""Shared pieces of the node benchmarks: set artifacts, the fixture map, poses on it."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Final

from trajset_ros.testing.fixture_map import POSES, fixture_map_path
from trajset_ros.testing.sets import write_fixture_sets

__all__ = ["POSES", "REPO_ROOT", "build_manifest", "percentiles_ms", "require_fixture_map"]

BENCH_SOURCE: Final[str] = "motion_profiles (benchmark)"
REPO_ROOT: Final[Path] = Path(__file__).resolve().parents[1]


def require_fixture_map() -> Path:
    """The real fixture map, or exit with a clear message."""
    path = fixture_map_path()
    if not path.is_file():
        sys.exit(f"fixture map not found: {path} (set TRAJSET_AV2_FIXTURES)")
    return path


def build_manifest(root: Path, k: int, seed: int = 0) -> Path:
    """Three sets of ``k`` vehicle-like futures (motion_profiles) and their manifest."""
    return write_fixture_sets(root, k, seed=seed, label="bench", source=BENCH_SOURCE)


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
