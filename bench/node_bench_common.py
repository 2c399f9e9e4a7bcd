"""Shared pieces of the node benchmarks: set artifacts, the fixture map, poses on it."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Final

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # test/support/
from support.fixture_map import POSES, fixture_map_path
from support.sets import write_fixture_sets

from trajset_ros.core.summary import latency_summary_ms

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
    """p50 / p90 / p99 / max (``core.summary.latency_summary_ms``) and mean, in milliseconds."""
    summary = latency_summary_ms(seconds)
    if not summary:
        return {}
    out: dict[str, float] = {k: round(v, 3) for k, v in summary.items()}
    out["mean"] = round(sum(seconds) * 1e3 / len(seconds), 3)
    out["n"] = len(seconds)
    return out
