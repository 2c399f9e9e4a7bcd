"""Synthetic AV2 scenarios: av2 loaders read them, determinism, ground truth, realism bounds."""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
import shapely

from trajset_ros.cli import main as cli_main
from trajset_ros.synth import generate_dataset
from trajset_ros.vector_map import VectorMap

SEED = 7
N_SCENES = 48


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synth")
    generate_dataset(root, N_SCENES, SEED, workers=1)
    return root


def _scenes(root: Path) -> list[Path]:
    return sorted(p for p in root.iterdir() if p.is_dir())


def _meta(d: Path) -> dict[str, Any]:
    meta: dict[str, Any] = json.loads((d / f"synth_meta_{d.name}.json").read_text())
    return meta


def test_layout_and_av2_loaders_read_every_file(dataset: Path) -> None:
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from av2.map.map_api import ArgoverseStaticMap

    dirs = _scenes(dataset)
    assert len(dirs) == N_SCENES
    for d in dirs:
        sid = d.name
        scenario = load_argoverse_scenario_parquet(d / f"scenario_{sid}.parquet")
        assert scenario.scenario_id == sid
        assert len(scenario.timestamps_ns) == 110
        focal = [t for t in scenario.tracks if t.track_id == scenario.focal_track_id]
        assert len(focal) == 1 and focal[0].category.value == 3
        assert focal[0].object_type.value == "vehicle"
        assert [s.timestep for s in focal[0].object_states] == list(range(110))
        assert [s.observed for s in focal[0].object_states] == [t < 50 for t in range(110)]
        assert any(t.track_id == "AV" for t in scenario.tracks)
        assert 4 <= len(scenario.tracks) <= 8
        static_map = ArgoverseStaticMap.from_json(d / f"log_map_archive_{sid}.json")
        ours = VectorMap.from_file(d / f"log_map_archive_{sid}.json")
        assert set(static_map.vector_lane_segments) == set(ours.lanes)
        assert len(static_map.vector_drivable_areas) >= 1
        assert _meta(d)["scenario_id"] == sid


def test_same_seed_gives_identical_bytes(tmp_path: Path) -> None:
    generate_dataset(tmp_path / "a", 6, 123, workers=1)
    generate_dataset(tmp_path / "b", 6, 123, workers=2)
    generate_dataset(tmp_path / "c", 6, 124, workers=1)
    da, db, dc = _digest(tmp_path / "a"), _digest(tmp_path / "b"), _digest(tmp_path / "c")
    assert da == db
    assert set(da).isdisjoint(dc)  # other seed: other scenario ids


def test_enters_intersection_matches_independent_shapely(dataset: Path) -> None:
    """The sidecar's ground truth against av2's own objects and per-point shapely tests."""
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )
    from av2.map.map_api import ArgoverseStaticMap

    truth = Counter()
    for d in _scenes(dataset):
        sid = d.name
        scenario = load_argoverse_scenario_parquet(d / f"scenario_{sid}.parquet")
        focal = next(t for t in scenario.tracks if t.track_id == scenario.focal_track_id)
        future = [s.position for s in focal.object_states if s.timestep >= 50]
        static_map = ArgoverseStaticMap.from_json(d / f"log_map_archive_{sid}.json")
        polys = [
            shapely.Polygon(ls.polygon_boundary[:, :2])
            for ls in static_map.vector_lane_segments.values()
            if ls.is_intersection
        ]
        expected = any(p.intersects(shapely.Point(xy)) for xy in future for p in polys)
        meta = _meta(d)
        assert meta["enters_intersection"] is expected, sid
        truth[expected] += 1
    assert truth[True] >= 5 and truth[False] >= 5


def test_cli_writes_scenes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["synth", str(tmp_path / "o"), "--scenes", "3", "--seed", "1"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["scenes"] == 3
    assert len(_scenes(tmp_path / "o")) == 3
    assert cli_main(["synth", str(tmp_path / "o"), "--scenes", "-1"]) == 2
