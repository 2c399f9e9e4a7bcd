"""``trajset evaluate`` on the real AV2 fixture: scores, baselines, refusal rule, bad input."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.sets import write_builder_named_sets

from trajset_ros.argoverse.scenarios import find_scenarios, load_focal_track, load_map
from trajset_ros.cli.main import main
from trajset_ros.core.geometry import to_map_frame
from trajset_ros.dac.exact import ExactDrivableArea
from trajset_ros.evaluate.methods import METHODS, MethodSetsError
from trajset_ros.evaluate.run import EvalConfig, EvaluationRefusedError, evaluate_scenes
from trajset_ros.evaluate.scenes import av2_scene_refs
from trajset_ros.evaluate.scoring import equal_count_rows
from trajset_ros.evaluate.stats import bootstrap_means
from trajset_ros.serve.settings import ServiceSettings
from trajset_ros.sets.artifacts import load_manifest
from trajset_ros.sets.clusters import ClusterScheme
from trajset_ros.sets.provenance import BuildScenes

K = 120
SETS = (
    ("intersection", "random"),
    ("non_intersection", "random"),
    ("all", "random"),
    ("intersection", "covernet"),
)


def write_sets(root: Path, used: BuildScenes | None, k: int = K) -> Path:
    """Builder-named sets (``<cluster>-<sampler>-k<K>``) and a manifest, with provenance."""
    return write_builder_named_sets(root, SETS, k, "random", used)


@pytest.fixture()
def out_of_sample(tmp_path: Path) -> Path:
    return write_sets(tmp_path / "sets", BuildScenes.of(["some-other-scene"], ["other-log"]))


def test_served_score_equals_brute_force_in_the_map_frame(
    out_of_sample: Path, fixture_scenario_dir: Path
) -> None:
    refs = av2_scene_refs([fixture_scenario_dir])
    strict = ServiceSettings(  # the paper's rule
        dac_margin_m=0.0, dac_min_kept=0, dac_off_road_unpruned=False
    )
    res = evaluate_scenes(EvalConfig(manifest=out_of_sample, settings=strict, progress=False), refs)
    assert res.provenance["status"] == "out_of_sample" and not res.skipped
    (rec,) = res.records
    # Independent: place every anchor in the map frame, test all 60 points exactly, brute force.
    files = find_scenarios(fixture_scenario_dir)[0]
    track, vm = load_focal_track(files), load_map(files)
    area = ExactDrivableArea.from_map(vm, 0.1)
    served = load_manifest(out_of_sample).load_served()[rec.scene_type].trajectories
    placed = to_map_frame(served, track.position_at_current, track.heading_at_current)
    inside = area.contains(placed).all(axis=1)
    dist = np.linalg.norm(placed - track.future_map()[None], axis=-1)
    i = METHODS.index("served")
    assert rec.k[i] == inside.sum() > 0
    assert rec.min_ade[i] == pytest.approx(dist.mean(axis=1)[inside].min(), abs=1e-5)
    assert rec.min_fde[i] == pytest.approx(dist[:, -1][inside].min(), abs=1e-5)
    j = METHODS.index("unpruned")
    assert rec.k[j] == K and rec.min_ade[j] == pytest.approx(dist.mean(axis=1).min(), abs=1e-5)
    assert rec.k[METHODS.index("equal_count")] == rec.k[i]
    assert rec.k[METHODS.index("constant_velocity")] == 1
    assert rec.k[METHODS.index("covernet")] >= 0  # built for the intersection cluster
    assert rec.future_compliant == bool(area.contains(track.future_map()).all())
    # The fixture creeps 2.1 m without entering the intersection: oracle is non-intersection.
    assert rec.scene_type == "intersection" and rec.oracle_cluster == "non_intersection"


def test_in_sample_is_refused_then_marked(tmp_path: Path, fixture_scenario_dir: Path) -> None:
    files = find_scenarios(fixture_scenario_dir)[0]
    sets = write_sets(tmp_path / "sets", BuildScenes.of([files.scenario_id]))
    out = tmp_path / "out"
    args = [str(fixture_scenario_dir), "--manifest", str(sets), "--out", str(out), "--no-progress"]
    assert main(["evaluate", *args]) == 2
    assert not out.exists()
    assert main(["evaluate", *args, "--allow-in-sample"]) == 0
    assert "IN-SAMPLE" in (out / "evaluate.md").read_text()
    doc = json.loads((out / "evaluate.json").read_text())
    assert doc["provenance"]["status"] == "in_sample"
    assert doc["provenance"]["first"] == [files.scenario_id]
    with (out / "evaluate.csv").open() as fh:
        assert {r["provenance"] for r in csv.DictReader(fh)} == {"in_sample"}
    with (out / "evaluate_scenes.csv").open() as fh:
        assert [r["provenance"] for r in csv.DictReader(fh)] == ["scenario_id"]
    assert (out / "evaluate.png").stat().st_size > 10_000


def test_overlap_by_sensor_log_is_refused(tmp_path: Path, fixture_scenario_dir: Path) -> None:
    scene = tmp_path / "data" / fixture_scenario_dir.name
    shutil.copytree(fixture_scenario_dir, scene)
    sid = find_scenarios(scene)[0].scenario_id
    (scene / f"window_meta_{sid}.json").write_text(json.dumps({"log_id": "log-a"}))
    sets = write_sets(tmp_path / "sets", BuildScenes.of(["another-window"], ["log-a"]))
    with pytest.raises(EvaluationRefusedError, match=r"1 of 1 scenes .*by sensor log 1"):
        evaluate_scenes(EvalConfig(manifest=sets, progress=False), av2_scene_refs([scene]))


def test_no_provenance_record_is_refused(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: Any
) -> None:
    sets = write_sets(tmp_path / "sets", None)
    out = tmp_path / "out"
    args = [str(fixture_scenario_dir), "--manifest", str(sets), "--out", str(out), "--no-progress"]
    assert main(["evaluate", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "info.build.scenes" in err[0] and "--allow-in-sample" in err[0]
    assert main(["evaluate", *args, "--allow-in-sample"]) == 0
    assert "UNKNOWN PROVENANCE" in (out / "evaluate.md").read_text()


def test_bad_scenes_are_skipped_and_counted(
    tmp_path: Path, out_of_sample: Path, fixture_scenario_dir: Path
) -> None:
    data = tmp_path / "data"
    good = data / "good"
    shutil.copytree(fixture_scenario_dir, good)
    no_map = data / "no_map"
    no_map.mkdir()
    shutil.copy(
        next(fixture_scenario_dir.glob("scenario_*.parquet")), no_map / "scenario_x.parquet"
    )
    broken = data / "broken"
    broken.mkdir()
    (broken / "scenario_y.parquet").write_bytes(b"not parquet")
    res = evaluate_scenes(
        EvalConfig(manifest=out_of_sample, progress=False), av2_scene_refs([data])
    )
    assert len(res.records) == 1 and res.scenes_total == 3
    assert res.skipped == {"bad_scenario_file": 1, "missing_map": 1}
    assert "scenario_y.parquet" in res.skip_examples["bad_scenario_file"]
    assert res.rows[0].n == 1  # nothing skipped is averaged in


def test_missing_set_is_refused_naming_the_manifest(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: Any
) -> None:
    sets = write_sets(tmp_path / "sets", BuildScenes.of([]))
    doc = json.loads(sets.read_text())
    del doc["sets"]["all-random-k120"]
    doc["serve"]["unknown"] = "intersection-random-k120"
    sets.write_text(json.dumps(doc))
    with pytest.raises(MethodSetsError, match=r"manifest.json: no T_full set 'all-random-k120'"):
        evaluate_scenes(EvalConfig(manifest=sets, progress=False), [])
    args = [str(fixture_scenario_dir), "--manifest", str(sets), "--out", str(tmp_path / "o")]
    assert main(["evaluate", *args]) == 2
    assert "all-random-k120" in capsys.readouterr().err


def test_bootstrap_interval_and_helpers() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 1.0, size=(400, 1))
    mean, lo, hi = bootstrap_means(x, np.ones_like(x), seed=1)
    assert lo[0] < mean[0] < hi[0]
    assert hi[0] - lo[0] == pytest.approx(2 * 1.96 / np.sqrt(400), rel=0.25)
    again = bootstrap_means(x, np.ones_like(x), seed=1)
    assert np.array_equal(again[1], lo) and np.array_equal(again[2], hi)
    bins = ClusterScheme().speed_bin
    assert [bins(s) for s in (0.0, 0.99, 1.0, 7.0, 15.0, 40.0)] == [
        "v00-01",
        "v00-01",
        "v01-05",
        "v05-10",
        "v15-up",
        "v15-up",
    ]
    rows = equal_count_rows(0, "abc", 100, 10)
    assert np.array_equal(rows, equal_count_rows(0, "abc", 100, 10)) and len(set(rows)) == 10


def test_an_over_budget_map_is_refused_before_it_is_read(
    fixture_scenario_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """evaluate reads a map as the map layer does: the size is checked on the file's stat."""
    from trajset_ros.argoverse.focal import SKIP_BAD_MAP
    from trajset_ros.core.budget import ENV_VAR
    from trajset_ros.evaluate.scenes import SceneSkipError

    monkeypatch.setenv(ENV_VAR, "map_json=10K")
    (ref,) = av2_scene_refs([fixture_scenario_dir])
    with pytest.raises(SceneSkipError, match="the map file holds") as err:
        ref.load()
    assert err.value.reason == SKIP_BAD_MAP
