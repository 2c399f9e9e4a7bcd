"""The small ones of issue 27: a denormal quaternion, symlinked scene folders, unreadable
folders, atomic synthetic writes."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

from trajset_ros.argoverse import scenarios as scenarios_mod
from trajset_ros.argoverse.scenarios import ScenarioError, find_scenarios
from trajset_ros.cli.main import main as cli_main
from trajset_ros.core.geometry import yaw_from_quaternion
from trajset_ros.synth.dataset import write_scene
from trajset_ros.synth.scene import generate_scene


@pytest.mark.parametrize(
    "q",
    [(0.0, 0.0, 0.0, 5e-324), (5e-324, 5e-324, 5e-324, 5e-324), (0.0, 0.0, 2.2e-308, 0.0)],
)
def test_a_denormal_quaternion_has_no_yaw(q: tuple[float, float, float, float]) -> None:
    """It raised OverflowError (the node answered internal_error instead of nan_pose)."""
    assert yaw_from_quaternion(*q) != yaw_from_quaternion(*q)  # NaN
    assert yaw_from_quaternion(0.0, 0.0, 5e-324, 1.0) == 0.0  # a denormal beside a unit w


def test_symlinked_scene_folders_are_followed_once(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: Any
) -> None:
    root = tmp_path / "split"
    root.mkdir()
    (root / "a").symlink_to(fixture_scenario_dir)
    (root / "b").symlink_to(fixture_scenario_dir)  # the same scene twice: searched once
    (root / "loop").symlink_to(root)  # a loop
    found = find_scenarios(root)
    assert [f.parquet_path.parent.name for f in found] == ["a"]
    assert cli_main(["av2", "info", str(root), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["num_kept"] == 1


def test_an_unreadable_folder_is_named_not_called_empty(tmp_path: Path, monkeypatch: Any) -> None:
    real_walk = os.walk

    def walk(top: Any, onerror: Any = None, followlinks: bool = False) -> Any:
        onerror(PermissionError(13, "Permission denied", str(top)))  # as for a mode-000 folder
        return real_walk(tmp_path / "nothing")

    monkeypatch.setattr(scenarios_mod.os, "walk", walk)
    with pytest.raises(ScenarioError, match=r"Permission denied \(cannot read the folder"):
        find_scenarios(tmp_path)


def test_synthetic_scenes_are_written_atomically(tmp_path: Path) -> None:
    written = write_scene(generate_scene(1, 0), tmp_path)
    assert written.map_path.stat().st_size > 100
    assert not [p for p in written.scenario_dir.iterdir() if p.name.startswith(".")]  # no temp left


@pytest.mark.parametrize(
    ("sec", "nanosec", "ok"), [(5, 2**32 - 1, False), (5, 10**9, False), (5, 10**9 - 1, True)]
)
def test_a_stamp_whose_nanosec_is_no_time_is_refused(
    sec: int, nanosec: int, ok: bool, fixture_map_path: Path, tmp_path: Path
) -> None:
    """nanosec 2**32 - 1 was accepted as a stamp 4.3 s later."""
    from support.fixture_map import FOCAL_XY, FOCAL_YAW
    from support.sets import write_fixture_sets

    from trajset_ros.argoverse.vector_map import VectorMap
    from trajset_ros.ros.track_msgs import odometry_msg, track_query
    from trajset_ros.serve.anchor_service import AnchorService
    from trajset_ros.serve.causes import REJECT_BAD_STAMP
    from trajset_ros.serve.settings import ServiceSettings

    msg = odometry_msg("t", 0, FOCAL_XY[0], FOCAL_XY[1], FOCAL_YAW)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    query = track_query(msg)
    assert (query.stamp_ns == sec * 10**9 + nanosec) is ok
    svc = AnchorService.from_manifest(write_fixture_sets(tmp_path, 50), ServiceSettings())
    svc.install_map(svc.build_map_state(VectorMap.from_file(fixture_map_path)))
    res = svc.answer(query)
    assert res.valid is ok and (ok or res.reason == REJECT_BAD_STAMP)
