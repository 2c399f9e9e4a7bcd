"""``trajset classify`` and the agreement evaluation, on the real AV2 fixture."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import orjson
import pytest

from trajset_ros.classify.evaluation import (
    Confusion,
    classify_files,
    evaluate,
    resolve_settings,
    scenarios_from_paths,
)
from trajset_ros.classify.settings import SETTING_PRESETS, ClassifierSettings
from trajset_ros.cli.main import main


def test_classify_lines(av2_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["classify", str(av2_root)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1
    line = lines[0]
    assert line.startswith("0a1e6f0a-1817-4a98-b02e-db8c9327d151  scene=intersection")
    assert "source=205119377" in line and "truth=0" in line and "reason=-" in line
    goals = line.split("goals=")[1].split()[0].split(",")
    assert goals[0] == "205119377"
    # the default reach bound (1.85 m/s x 6 s + 10 m = 21 m) enters the two intersection lanes
    assert set(goals) == {"205119377", "205119424", "205119385"}
    assert main(["classify", str(av2_root), "--setting", "paper_unbounded"]) == 0
    goals = capsys.readouterr().out.split("goals=")[1].split()[0].split(",")
    assert set(goals) == {"205119377", "205119424", "205119435", "205119385", "205119357"}


def test_classify_json(fixture_scenario_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parquet = next(fixture_scenario_dir.glob("scenario_*.parquet"))
    assert main(["classify", str(parquet), "--json", "--max-goal-distance", "5"]) == 0
    rec = orjson.loads(capsys.readouterr().out)
    assert rec["source_lane"] == 205119377
    assert rec["goal_lanes"] == [205119377]  # the intersection starts ~10 m ahead
    assert rec["tag"] == 0 and rec["scene_type"] == "non_intersection"
    assert rec["ground_truth"] == 0
    assert [c["lane_id"] for c in rec["candidates"]] == [205119377, 205119494]
    assert rec["goal_distance_bound_m"] == 5.0


def test_classify_eval(av2_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["classify", "--eval", str(av2_root)]) == 0
    out = capsys.readouterr().out
    assert "1 of 1 scenarios evaluated" in out
    for name in SETTING_PRESETS:
        assert f"| {name} |" in out
    # paper default: tag 1 against truth 0 -> agreement 0 on this one scene
    assert "| paper | 0 | 1 | 0 | 0 | 0 | 0 | 0.0% |" in out
    assert main(["classify", "--eval", str(av2_root), "--json", "--settings", "paper"]) == 0
    report = orjson.loads(capsys.readouterr().out)
    assert report["settings"]["paper"]["truth0_tag1"] == 1
    assert report["settings"]["paper"]["agreement"] == 0.0


def test_bad_scenarios_are_skipped(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "good"
    shutil.copytree(fixture_scenario_dir, good)
    no_map = tmp_path / "no_map"
    no_map.mkdir()
    shutil.copy(next(fixture_scenario_dir.glob("scenario_*.parquet")), no_map)
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "scenario_broken.parquet").write_bytes(b"not parquet")
    bad_map = tmp_path / "bad_map"
    shutil.copytree(fixture_scenario_dir, bad_map)
    next(bad_map.glob("log_map_archive_*.json")).write_text("{")
    files = scenarios_from_paths([tmp_path])
    settings = resolve_settings(["paper"])
    recs = {f.parquet_path.parent.name: classify_files(f, settings) for f in files}
    assert recs["good"].skip_reason is None and recs["good"].results["paper"].tag == 1
    assert recs["no_map"].skip_reason == "missing_map"
    assert recs["corrupt"].skip_reason == "bad_scenario_file"
    assert recs["bad_map"].skip_reason == "bad_map_file"
    assert "bad_map" in (recs["bad_map"].error or "")
    report = evaluate(recs.values(), settings)
    assert report.num_evaluated == 1
    assert report.skipped == {"missing_map": 1, "bad_scenario_file": 1, "bad_map_file": 1}
    assert main(["classify", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4 and sum("scene=skipped" in ln for ln in lines) == 3


def test_usage_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["classify"]) == 2
    assert main(["classify", str(tmp_path / "missing")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["classify", "--eval", str(tmp_path), "--settings", "nope"]) == 2
    assert main(["classify", str(tmp_path), "--search-radius", "-1"]) == 2
    assert "search_radius_m" in capsys.readouterr().err


def test_confusion_figures() -> None:
    c = Confusion()
    for truth, tag in [(0, 0), (0, 0), (1, 1), (1, 0), (1, None)]:
        c.add(truth, tag)
    assert c.total == 5 and c.unknown == 1
    assert c.agreement == pytest.approx(3 / 5)
    assert c.agreement_classified == pytest.approx(3 / 4)
    assert c.unknown_share == pytest.approx(1 / 5)


def av2_ground_truth(map_path: Path, future: np.ndarray) -> int:
    """Independent reference: av2's map API polygons, matplotlib point-in-polygon on a
    densified future (0.05 m steps)."""
    from av2.map.map_api import ArgoverseStaticMap
    from matplotlib.path import Path as MplPath

    avm = ArgoverseStaticMap.from_json(map_path)
    steps = [
        np.linspace(
            future[i], future[i + 1], 2 + int(np.linalg.norm(future[i + 1] - future[i]) / 0.05)
        )
        for i in range(len(future) - 1)
    ]
    pts = np.vstack(steps)
    for ls in avm.get_scenario_lane_segments():
        if not ls.is_intersection or ls.lane_type.value == "BIKE":
            continue
        poly = MplPath(ls.polygon_boundary[:, :2])
        if (
            poly.contains_points(pts, radius=1e-6).any()
            or poly.contains_points(pts, radius=-1e-6).any()
        ):
            return 1
    return 0


def test_eval_real_sensor_windows(fixture_sensor_log: Path, tmp_path: Path) -> None:
    """40 real windows from the fixture sensor log (maps cropped to 50 m, as AV2 local maps):
    every record is consistent, the ground truth matches an independent av2 reference, the
    matrix adds up."""
    from trajset_ros.argoverse.scenarios import load_focal_track
    from trajset_ros.argoverse.sensor_convert import convert_sensor_log

    summary = convert_sensor_log(
        fixture_sensor_log, tmp_path, stride=30, limit=40, map_radius_m=50.0
    )
    assert summary.num_written == 40
    files = scenarios_from_paths([tmp_path])
    settings = resolve_settings(SETTING_PRESETS)
    recs = [classify_files(f, settings) for f in files]
    assert all(r.skip_reason is None for r in recs)
    truths = set()
    for f, rec in zip(files, recs, strict=True):
        future = load_focal_track(f).future_map()
        assert rec.truth == av2_ground_truth(f.map_path, future), f.scenario_id
        truths.add(rec.truth)
        for name, res in rec.results.items():
            if res.tag is None:
                assert res.reason and not res.goal_lanes
            elif SETTING_PRESETS[name].tag_rule == "any":
                vm_inter = [c.is_intersection for c in res.candidates]
                assert res.candidates[0].lane_id == res.source_lane
                assert res.tag == 1 or not any(vm_inter[:1])
    assert truths == {0, 1}  # both labels occur in these windows
    report = evaluate(recs, settings)
    for c in report.confusion.values():
        assert c.total == len(recs)
    # a bound can only drop goal lanes: never more intersection tags than unbounded
    paper, bounded = report.confusion["paper_unbounded"], report.confusion["paper"]
    assert bounded.get(0, 1) + bounded.get(1, 1) <= paper.get(0, 1) + paper.get(1, 1)
    assert bounded.unknown == paper.unknown


def test_eval_synthetic_scenes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """48 synthetic scenes (branch synth): the map-computed ground truth equals the generator's
    own label, and Algorithm 1 agrees with it on most scenes (2,000-scene figures: bench)."""
    from trajset_ros.synth import generate_dataset

    generate_dataset(tmp_path, 48, 11, workers=1)
    assert main(["classify", "--eval", str(tmp_path), "--json"]) == 0
    report = orjson.loads(capsys.readouterr().out)
    assert report["num_evaluated"] == 48
    assert report["synth_label_checked"] == 48
    assert report["synth_label_agree"] == 48
    assert 0 < report["truth_positive"] < 48
    s = report["settings"]
    # AV2-sized map crops (synth generator 3): the unbounded DFS reaches far junctions that a
    # standing car's future never enters, so the bounded default beats it
    assert s["paper_unbounded"]["agreement"] >= 0.75
    assert s["paper"]["agreement"] >= s["paper_unbounded"]["agreement"]
    # unbounded DFS never misses an intersection the future enters (recall 1 on these maps)
    assert s["paper_unbounded"]["truth1_tag0"] == 0
    # the literal reading (source lane decides) misses approaches that "any" catches
    assert s["literal_first_lane"]["truth1_tag0"] > s["paper_unbounded"]["truth1_tag0"]


def test_eval_moving_split(av2_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the fixture focal track ends 1.89 m from its t=49 position (it creeps ~2.1 m of path)
    assert main(["classify", "--eval", str(av2_root), "--json", "--min-displacement", "1.8"]) == 0
    assert orjson.loads(capsys.readouterr().out)["moving"]["num_evaluated"] == 1
    assert main(["classify", "--eval", str(av2_root), "--json", "--min-displacement", "2"]) == 0
    assert orjson.loads(capsys.readouterr().out)["moving"]["num_evaluated"] == 0


def test_classify_many_jobs(tmp_path: Path, fixture_scenario_dir: Path) -> None:
    from trajset_ros.classify.evaluation import classify_many

    for name in ("a", "b", "c"):
        shutil.copytree(fixture_scenario_dir, tmp_path / name)
    files = scenarios_from_paths([tmp_path])
    settings = resolve_settings(["paper", "paper_unbounded"])
    serial = [r.to_dict() for r in classify_many(files, settings, jobs=1)]
    parallel = [r.to_dict() for r in classify_many(files, settings, jobs=2)]
    assert serial == parallel and len(serial) == 3
    assert [r["path"] for r in serial] == [str(f.parquet_path) for f in files]


# ---- the classifier flags (cli/classifier_args.py), shared by classify and build ----


def _flag_settings(argv: list[str]) -> ClassifierSettings:
    from trajset_ros.cli.classifier_args import classifier_settings
    from trajset_ros.cli.main import build_parser

    return classifier_settings(build_parser().parse_args(argv))


def test_every_classifier_field_has_one_flag() -> None:
    from trajset_ros.cli.classifier_args import CLASSIFIER_FLAGS

    fields = [f.name for f in dataclasses.fields(ClassifierSettings)]
    assert sorted(f.field for f in CLASSIFIER_FLAGS) == sorted(fields)
    assert len({f.flag for f in CLASSIFIER_FLAGS}) == len(fields)


@pytest.mark.parametrize("command", [["classify", "x"], ["build", "x", "--out", "y"]])
def test_classifier_flags_override_the_preset(command: list[str]) -> None:
    # No flag: the paper preset, which is ClassifierSettings' own defaults (SPEC 3).
    assert _flag_settings(command) == SETTING_PRESETS["paper"] == ClassifierSettings()
    assert _flag_settings([*command, "--setting", "bound_50m"]) == SETTING_PRESETS["bound_50m"]
    every = [
        "--search-radius", "4", "--heading-threshold", "20", "--max-goal-distance", "30",
        "--dfs-roots", "all_candidates", "--goal-horizon", "5", "--goal-margin", "7",
        "--tag-rule", "first",
    ]  # fmt: skip
    assert _flag_settings([*command, *every]) == ClassifierSettings(
        4.0, 20.0, 30.0, "all_candidates", 5.0, 7.0, "first"
    )
    # Explicit flags override only their field of the preset; "none" unsets a bound.
    got = _flag_settings(
        [*command, "--setting", "all_candidates", "--goal-margin", "3", "--goal-horizon", "none"]
    )
    assert got == dataclasses.replace(
        SETTING_PRESETS["all_candidates"], goal_margin_m=3.0, goal_horizon_s=None
    )
    assert got == dataclasses.replace(SETTING_PRESETS["all_candidates_unbounded"], goal_margin_m=3)
    got = _flag_settings([*command, "--setting", "bound_50m", "--max-goal-distance", "none"])
    assert got == SETTING_PRESETS["paper_unbounded"]
    unbounded = _flag_settings([*command, "--goal-horizon", "none"])
    assert unbounded == SETTING_PRESETS["paper_unbounded"]


def test_classify_takes_every_classifier_flag(
    fixture_scenario_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    parquet = str(next(fixture_scenario_dir.glob("scenario_*.parquet")))
    args = ["classify", parquet, "--json"]
    assert main(args) == 0
    preset_bound = orjson.loads(capsys.readouterr().out)["goal_distance_bound_m"]
    assert main([*args, "--goal-margin", "4"]) == 0  # speed * 6 s + 4 m instead of + 10 m
    bound = orjson.loads(capsys.readouterr().out)["goal_distance_bound_m"]
    assert preset_bound - bound == pytest.approx(6.0)
    assert main([*args, "--goal-horizon", "none", "--max-goal-distance", "5"]) == 0
    assert orjson.loads(capsys.readouterr().out)["goal_distance_bound_m"] == 5.0
    assert main(["classify", parquet, "--goal-margin", "-1"]) == 2
    assert "goal_margin_m" in capsys.readouterr().err


# ---- the reach bound (SPEC 3): the tag does not depend on how large the map crop is ----

# A real fixture-log window (stride 5): a car standing (0.02 m/s, 0.2 m in 6 s) whose lanes lead,
# 89 lanes away in the whole log map, into an intersection that a 50 m crop does not hold.
STANDING_WINDOW = ("912fa1d7-e3dc-4612-a86b-b6aa74919792", 45)


def test_reach_bound_tag_is_independent_of_the_map_crop(
    fixture_sensor_log: Path, tmp_path: Path
) -> None:
    from trajset_ros.argoverse.sensor_convert import write_window
    from trajset_ros.argoverse.sensor_log import load_sensor_log
    from trajset_ros.argoverse.sensor_windows import Window

    log = load_sensor_log(fixture_sensor_log)
    window = Window(*STANDING_WINDOW)
    settings = resolve_settings(["paper", "paper_unbounded"])
    recs = {
        radius: classify_files(
            write_window(log, window, tmp_path / f"r{radius}", map_radius_m=radius), settings
        )
        for radius in (None, 50.0)
    }
    whole, crop = recs[None], recs[50.0]
    assert whole.truth == crop.truth == 0 and whole.speed is not None and whole.speed < 0.1
    # the default: goal lanes within 0.02 m/s x 6 s + 10 m, the same with either map
    bounded = whole.results["paper"], crop.results["paper"]
    assert [r.tag for r in bounded] == [0, 0]
    assert bounded[0].goal_lanes == bounded[1].goal_lanes
    assert bounded[0].goal_distance_bound_m == pytest.approx(whole.speed * 6 + 10)
    # the unbounded search reaches whatever the map holds: intersection with the whole map
    unbounded = whole.results["paper_unbounded"], crop.results["paper_unbounded"]
    assert [r.tag for r in unbounded] == [1, 0]
    assert len(unbounded[0].goal_lanes) > len(unbounded[1].goal_lanes)
