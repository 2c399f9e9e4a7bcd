"""The paper's Figure 2 on the real AV2 fixture: ``trajset classify PATH --plot OUT.png``."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from trajset_ros.argoverse.scenarios import find_scenarios
from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.classify.lane_graph import get_lane_graph
from trajset_ros.classify.scene_type import classify_scene
from trajset_ros.classify.settings import SETTING_PRESETS
from trajset_ros.cli.main import main
from trajset_ros.report import figure2
from trajset_ros.report.figure2 import (
    SCENES_PER_FIGURE,
    PlotError,
    plot_classification,
    plot_scenario,
    scene_drawing,
)


def _is_png(path: Path) -> tuple[int, int]:
    with Image.open(path) as im:
        assert im.format == "PNG"
        return im.size


def test_plot_scenario_draws_the_fixture(fixture_scenario_dir: Path, tmp_path: Path) -> None:
    files = find_scenarios(fixture_scenario_dir)[0]
    out, result = plot_scenario(files, SETTING_PRESETS["paper"], tmp_path / "f.png")
    assert out == tmp_path / "f.png"
    width, height = _is_png(out)
    assert width >= 1600 and height >= 450  # one row of the four panels
    # The fixture's README: source 205119377, reachable intersection lanes: tag 1.
    assert result.tag == 1 and result.source_lane == 205119377
    assert {205119424, 205119385} <= set(result.goal_lanes)


def test_the_scene_holds_the_papers_tracks(fixture_scenario_dir: Path) -> None:
    files = find_scenarios(fixture_scenario_dir)[0]
    scene = scene_drawing(files, SETTING_PRESETS["paper"])
    # past (green) up to t=49, future (red) from the pose at t=49 to t=109
    assert scene.history is not None and len(scene.history) == 50
    assert scene.future is not None and len(scene.future) == 61
    np.testing.assert_array_equal(scene.future[0], scene.position)
    np.testing.assert_array_equal(scene.history[-1], scene.position)
    # every other actor of the parquet (av2's loader), observed up to t=49
    frame = pd.read_parquet(files.parquet_path)
    others = frame[(frame.track_id != frame.focal_track_id.iloc[0]) & (frame.timestep <= 49)]
    assert len(scene.actors) == others.track_id.nunique() > 0
    assert sum(len(a) for a in scene.actors) == len(others)


def test_cli_plot(av2_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fig2.png"
    assert main(["classify", str(av2_root), "--plot", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert line == f"0a1e6f0a-1817-4a98-b02e-db8c9327d151  scene=intersection  plot={out}"
    _is_png(out)


def test_cli_plot_several_scenarios_one_figure_one_row_each(
    fixture_scenario_dir: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert SCENES_PER_FIGURE == 4
    monkeypatch.setattr(figure2, "SCENES_PER_FIGURE", 2)  # two pages from three scenes
    root = tmp_path / "data"
    ids = ["s0", "s1", "s2"]
    for sid in ids:
        d = root / sid
        d.mkdir(parents=True)
        for f in fixture_scenario_dir.iterdir():
            stem = f.name.replace(fixture_scenario_dir.name, sid)
            shutil.copy(f, d / stem)
    out = tmp_path / "f.png"
    assert main(["classify", str(root), "--plot", str(out)]) == 0
    # two scenes in panels on the first page, the third on the next
    assert sorted(p.name for p in tmp_path.glob("f*.png")) == ["f.png", "f_2.png"]
    lines = capsys.readouterr().out.splitlines()
    assert lines == [
        f"{sid}  scene=intersection  plot={out if i < 2 else tmp_path / 'f_2.png'}"
        for i, sid in enumerate(ids)
    ]
    (_, h2), (_, h1) = _is_png(out), _is_png(tmp_path / "f_2.png")
    assert h2 > 1.8 * h1


def test_cli_plot_usage_and_unreadable_scenes(
    fixture_scenario_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["classify", str(fixture_scenario_dir), "--plot", str(tmp_path / "f.jpg")]) == 2
    assert "expected a .png file name" in capsys.readouterr().err
    bad = tmp_path / "bad" / "x"
    bad.mkdir(parents=True)
    (bad / "scenario_x.parquet").write_bytes(b"junk")
    shutil.copy(
        next(fixture_scenario_dir.glob("log_map_archive_*.json")), bad / "log_map_archive_x.json"
    )
    assert main(["classify", str(bad), "--plot", str(tmp_path / "f.png")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"trajset classify --plot: {bad / 'scenario_x.parquet'}: cannot draw:")
    assert "\n" not in err and not (tmp_path / "f.png").exists()
    with pytest.raises(PlotError):
        plot_scenario(find_scenarios(bad)[0], SETTING_PRESETS["paper"], tmp_path / "g.png")


def test_plot_an_unknown_tag_far_from_every_lane(fixture_map_path: Path, tmp_path: Path) -> None:
    vm = VectorMap.from_file(fixture_map_path)
    graph = get_lane_graph(vm)
    pos = np.array([-300.0, 1300.0])
    result = classify_scene(graph, pos, 0.0)
    assert result.tag is None and not result.candidates
    out = plot_classification(vm, graph, result, pos, 0.0, tmp_path / "u.png", search_radius_m=5)
    _is_png(out)
