"""`trajset demo` end to end on a small embedded default (the job `make demo` runs)."""

from __future__ import annotations

import json
from pathlib import Path

from trajset_ros.cli.main import main


def test_demo_builds_sets_and_replays_the_real_scene_through_the_node(
    av2_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "demo"
    code = main(
        ["demo", "--out", str(out), "--scenes", "40", "--sizes", "10", "20",
         "--dac-scenes", "5", "--workers", "1", "--fixtures", str(av2_root)]
    )  # fmt: skip
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    # synthetic scenes + the real forecasting scenario + the sensor-log windows were built
    assert summary["data"]["synthetic_scenes"] == 40
    assert summary["data"]["sensor_windows"] > 0
    manifest = json.loads((out / "sets" / "manifest.json").read_text())
    assert {"intersection", "non_intersection", "unknown"} <= set(manifest["serve"])
    # the real fixture scenario replayed through the node: 50 observed states answered or
    # dropped and counted (replayed at 20x, the latest state of the track wins)
    node = summary["node"]
    assert node["answers"] + node["dropped"] == 50 and node["answers"] > 0
    last = node["last"]
    assert last["valid"] and last["scene_type"] == "intersection"
    assert last["track_id"] == "138951"
    assert 0 < last["k_kept"] <= last["k_total"]
    # the set of its speed cluster (the default scheme: speed bins over every scene type; the
    # fixture's focal moves at 1.85 m/s), or the one that cluster falls back to
    assert last["cluster"] == "all_v01-05"
    assert last["set_name"] == manifest["clusters"]["served_by"][last["cluster"]]["set"]
    assert (out / "scene_replayed.png").stat().st_size > 10_000
    assert (out / "report" / "report.md").is_file()
    # the sets never saw the sensor-log windows: the evaluation on them is out of sample
    assert summary["evaluate"]["provenance"] == "out_of_sample"
    assert summary["evaluate"]["overall"]
