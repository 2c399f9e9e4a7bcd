"""The pruning rule on a real standing window (SPEC section 4): a parked car keeps its anchors.

Sets from a small real build (synthetic scenes, whose focal vehicles stand, queue and drive,
``trajset build`` with the default scheme); a window of the real fixture sensor log whose focal
vehicle stands off the drivable area, converted by ``trajset av2 from-sensor-log`` and read back
through av2's loaders; the serving core's answer under the default rule against issue 17's
rule (off-road agents pruned like any other).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from trajset_ros.argoverse.sensor_convert import write_window
from trajset_ros.argoverse.sensor_log import load_sensor_log
from trajset_ros.argoverse.sensor_windows import enumerate_windows
from trajset_ros.argoverse.window_split import focal_displacement
from trajset_ros.cli.main import main as trajset
from trajset_ros.dac.exact import ExactDrivableArea
from trajset_ros.dac.modes import DAC_MODE_FALLBACK, DAC_MODE_OFF_ROAD_UNPRUNED
from trajset_ros.dac.placement import place_set
from trajset_ros.evaluate.scenes import EvalScene, av2_scene_refs
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.query import TrackQuery
from trajset_ros.serve.result import AnchorResult
from trajset_ros.serve.settings import ServiceSettings

STANDING_M = 0.5  # the window's focal track moves less than this over its future
END_TOLERANCE_M = 0.5


@pytest.fixture(scope="module")
def manifest(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("standing")
    assert trajset(["synth", str(root / "data"), "--scenes", "150", "--seed", "1"]) == 0
    args = ["build", str(root / "data"), "--out", str(root / "sets"), "--sizes", "100"]
    assert (
        trajset(
            [*args, "--samplers", "random", "--dac-scenes", "2", "--workers", "1", "--no-progress"]
        )
        == 0
    )
    return root / "sets" / "manifest.json"


@pytest.fixture(scope="module")
def parked(fixture_sensor_log: Path, tmp_path_factory: pytest.TempPathFactory) -> EvalScene:
    """The first stride-5 window whose focal vehicle stands off the strict drivable area."""
    log = load_sensor_log(fixture_sensor_log)
    out = tmp_path_factory.mktemp("windows")
    area: ExactDrivableArea | None = None
    for w in enumerate_windows(log, 5):
        if focal_displacement(log, w) >= STANDING_M:
            continue
        files = write_window(log, w, out)
        scene = next(r for r in av2_scene_refs([out]) if r.scenario_id == files.scenario_id).load()
        area = area or ExactDrivableArea.from_map(scene.vector_map, 0.1)
        if not area.contains(scene.position[None, :])[0]:
            return scene
    raise AssertionError("the fixture log has no standing off-road window")


def _answer(manifest: Path, scene: EvalScene, settings: ServiceSettings) -> AnchorResult:
    svc = AnchorService.from_manifest(manifest, settings)
    svc.install_map(svc.build_map_state(scene.vector_map))
    x, y = float(scene.position[0]), float(scene.position[1])
    q = TrackQuery(scene.track_id, "map", scene.stamp_ns, x, y, float(scene.yaw), scene.speed)
    return svc.answer(q)


def _best_end_error(res: AnchorResult, scene: EvalScene) -> float:
    placed = place_set(res.local_set[res.anchor_ids], *res.pose)
    return float(np.linalg.norm(placed[:, -1] - scene.future[-1], axis=1).min())


def test_a_parked_car_off_the_area_keeps_an_anchor_at_its_true_end_point(
    manifest: Path, parked: EvalScene
) -> None:
    res = _answer(manifest, parked, ServiceSettings())  # the node's defaults
    assert res.valid and res.dac_mode == DAC_MODE_OFF_ROAD_UNPRUNED
    assert res.k_kept == res.k_total > 0
    assert _best_end_error(res, parked) <= END_TOLERANCE_M
    # issue 17's rule (min_kept scaled to K = 100: 10, as 100 of 1000) serves the least
    # off-road anchors: they drive onto the road
    old = ServiceSettings(dac_margin_m=2.0, dac_min_kept=10, dac_off_road_unpruned=False)
    before = _answer(manifest, parked, old)
    assert before.valid and before.dac_mode == DAC_MODE_FALLBACK
    assert _best_end_error(before, parked) > END_TOLERANCE_M
