"""The ``kmeans`` peer sampler, ``trajset evaluate``'s ``kmeans`` baseline, ``trajset choose``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.motion_profiles import generate_futures
from support.sets import write_builder_named_sets

from trajset_ros.argoverse.scenarios import find_scenarios, load_focal_track
from trajset_ros.cli.main import main
from trajset_ros.evaluate.choose import WindowScore, candidates, choose, rank_key
from trajset_ros.evaluate.methods import METHODS
from trajset_ros.evaluate.run import EvalConfig, evaluate_scenes
from trajset_ros.evaluate.scenes import av2_scene_refs
from trajset_ros.sets import metrics, registry
from trajset_ros.sets.artifacts import load_manifest, load_set, save_set
from trajset_ros.sets.kmeans import _medoids
from trajset_ros.sets.provenance import BuildScenes

K = 60


# --- the sampler ------------------------------------------------------------------------------


def test_kmeans_is_seeded_deterministic_and_records_its_run() -> None:
    pool = generate_futures(3000, seed=4)
    a = registry.sample("kmeans", pool, 80, seed=3)
    b = registry.sample("kmeans", pool, 80, seed=3)
    c = registry.sample("kmeans", pool, 80, seed=4)
    assert np.array_equal(a.indices, b.indices) and not np.array_equal(a.indices, c.indices)
    assert len(np.unique(a.indices)) == 80  # medoids of a partition: distinct pool members
    for key in ("max_iter", "tol", "iterations", "init", "init_sample", "pca_dims"):
        assert key in a.info
    assert a.info["max_iter"] == 25 and a.info["tol"] == 1e-4
    assert a.info["pca_explained"] >= 0.99999
    assert registry.sample("kmeans", pool, 80, seed=3, max_iter=2).info["iterations"] <= 2


def test_kmeans_anchors_cover_better_than_a_random_draw() -> None:
    pool = generate_futures(4000, seed=8)
    km = registry.sample("kmeans", pool, 100, seed=0)
    rnd = registry.sample("random", pool, 100, seed=0)
    assert metrics.lb_min_ade(pool[km.indices], pool) < 0.8 * metrics.lb_min_ade(
        pool[rnd.indices], pool
    )


def test_medoid_is_the_members_nearest_by_ade_brute_force() -> None:
    rng = np.random.default_rng(1)
    trajs = rng.normal(size=(200, 60, 2))
    centroids = rng.normal(size=(7, 60, 2))
    labels = rng.integers(0, 6, size=200)  # cluster 6 stays empty
    got, empty = _medoids(trajs, centroids, labels)
    assert empty == 1
    for c in range(6):
        members = np.flatnonzero(labels == c)
        d = [metrics.ade(trajs[i], centroids[c]) for i in members]
        assert got[c] == members[int(np.argmin(d))]
    d6 = [metrics.ade(trajs[i], centroids[6]) if i not in got[:6] else np.inf for i in range(200)]
    assert got[6] == int(np.argmin(d6))


def test_kmeans_is_a_labelled_peer_and_the_fixed_rank_is_unchanged() -> None:
    spec = registry.sampler_spec("kmeans")
    assert not spec.paper and "peer" in registry.method_title("kmeans", None)
    assert registry.SERVE_PREFERENCE[:5] == ("rids", "random-threshold", "random", "metric",
                                             "covernet")  # fmt: skip
    assert "kmeans" in registry.DEFAULT_SAMPLERS
    with pytest.raises(ValueError, match="pca_variance"):
        registry.sample("kmeans", generate_futures(300, seed=1), 10, seed=0, pca_variance=0.0)


# --- the ranking rule ---------------------------------------------------------------------------


def _w(key: str, ade: list[float], fde: list[float]) -> WindowScore:
    return WindowScore("s", "u", key, np.array(ade), np.array(fde))


def test_rank_key_sums_the_two_ranks_and_breaks_ties_on_minade() -> None:
    labels = ("rids-tau0.2", "metric", "kmeans")
    # rids: lowest minADE, most misses; kmeans: second minADE, no miss -> rank sum 2+1 = 3 vs
    # rids 1+3 = 4, metric 3+1 = 4.
    ws = [_w("a", [0.5, 0.9, 0.6], [3.0, 1.0, 1.0]), _w("a", [0.5, 0.9, 0.6], [1.0, 1.0, 1.0])]
    doc = rank_key(ws, labels, min_windows=1)
    assert doc["winner"] == "kmeans"
    assert doc["figures"]["rids-tau0.2"]["rank_sum"] == 4
    assert doc["figures"]["metric"]["rank_miss"] == 1  # ties share the lowest rank
    assert rank_key(ws, labels, min_windows=3)["winner"] is None  # too few: the fixed rank
    # nothing kept counts as a miss, and is left out of minADE
    doc = rank_key([_w("a", [np.nan, 0.9, 0.9], [np.nan, 1.0, 1.0])], labels, 1)
    assert doc["figures"]["rids-tau0.2"]["miss_2m"] == 1.0 and doc["winner"] == "metric"


# --- on the real fixture scene -------------------------------------------------------------------


def _sets_with_truth(root: Path, scenario_dir: Path) -> Path:
    """Builder-named sets; ``all-kmeans`` holds the fixture's true future (it must win)."""
    sets = [
        ("intersection", "random"),
        ("non_intersection", "random"),
        ("all", "random"),
        ("all", "metric"),
    ]
    path = write_builder_named_sets(
        root, sets, K, "random", BuildScenes.of(["some-other-scene"], ["other-log"])
    )
    track = load_focal_track(find_scenarios(scenario_dir)[0])
    truth = track.future_local()  # (60, 2) actor frame
    trajs = generate_futures(K, seed=42)
    trajs[7] = truth
    save_set(root / f"all-kmeans-k{K}.npz", trajs, {"cluster": "all", "sampler": "kmeans"})
    doc = json.loads(path.read_text())
    s = load_set(root / f"all-kmeans-k{K}.npz")
    doc["sets"][f"all-kmeans-k{K}"] = {
        "file": f"all-kmeans-k{K}.npz",
        "cluster": "all",
        "sampler": "kmeans",
        "size": K,
        "requested_size": K,
        "sha256": s.metadata["sha256"],
    }
    path.write_text(json.dumps(doc))
    return path


def test_choose_serves_the_winner_and_evaluate_agrees(
    tmp_path: Path, fixture_scenario_dir: Path
) -> None:
    manifest = _sets_with_truth(tmp_path / "sets", fixture_scenario_dir)
    m = load_manifest(manifest)
    cands = candidates(m)
    assert cands.size == K and cands.labels == ("random", "metric", "kmeans")
    # intersection has its own random set; metric and kmeans fall back to the T_full set
    assert cands.sets["random"]["intersection"] == f"intersection-random-k{K}"
    assert cands.sets["kmeans"]["intersection"] == f"all-kmeans-k{K}"
    refs = av2_scene_refs([fixture_scenario_dir])
    before = evaluate_scenes(EvalConfig(manifest=manifest, progress=False), refs).records[0]
    km = METHODS.index("kmeans")
    assert before.min_ade[km] == pytest.approx(0.0, abs=1e-5)  # the all-scenes k-means baseline
    record = choose(manifest, refs, min_windows=1)
    key = before.scene_type
    doc = record["by_key"][key]
    assert doc["winner"] == "kmeans" and doc["set"] == f"all-kmeans-k{K}"
    assert doc["fixed_rank_set"] == f"{key}-random-k{K}"
    assert doc["margin"]["vs_fixed_rank"]["min_ade_gain_pct"] == pytest.approx(100.0, abs=0.01)
    after_manifest = load_manifest(manifest)
    assert after_manifest.serve[key] == f"all-kmeans-k{K}"
    assert after_manifest.info["serve_choice"]["fixed_rank_serve"][key] == f"{key}-random-k{K}"
    # keys without tuning windows keep the fixed rank
    other = next(k for k in record["by_key"] if k != key)
    assert record["by_key"][other]["winner"] is None
    after = evaluate_scenes(EvalConfig(manifest=manifest, progress=False), refs).records[0]
    served = METHODS.index("served")
    assert after.min_ade[served] == pytest.approx(doc["figures"]["kmeans"]["min_ade"], abs=1e-5)
    assert before.min_ade[served] == pytest.approx(doc["figures"]["random"]["min_ade"], abs=1e-5)
    # a re-run chooses from the fixed rank again (not from its own earlier choice)
    again = choose(manifest, refs, min_windows=2)
    assert again["by_key"][key]["winner"] is None
    assert load_manifest(manifest).serve[key] == f"{key}-random-k{K}"


def test_choose_cli_refuses_in_sample_windows_in_one_line(
    tmp_path: Path, fixture_scenario_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sid = find_scenarios(fixture_scenario_dir)[0].scenario_id
    manifest = write_builder_named_sets(
        tmp_path / "sets",
        [("intersection", "random"), ("non_intersection", "random"), ("all", "random")],
        K,
        "random",
        BuildScenes.of([sid], []),
    )
    before = manifest.read_bytes()
    assert main(["choose", str(fixture_scenario_dir), "--manifest", str(manifest)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "in-sample" in err[0]
    assert manifest.read_bytes() == before


def test_the_leader_replaces_the_fixed_rank_only_on_evidence() -> None:
    labels = ("rids-tau0.2", "kmeans")

    def window(unit: str, fixed: float, lead: float) -> WindowScore:
        return WindowScore(unit, unit, "a", np.array([fixed, lead]), np.array([1.0, 1.0]))

    noisy = [window(f"t{i}", 0.5, 0.5 - d) for i, d in enumerate([0.1, -0.08, 0.05, -0.04])]
    doc = rank_key(noisy, labels, 1, "rids-tau0.2")
    assert doc["leader"] == "kmeans" and doc["winner"] is None
    assert doc["evidence"]["lo_m"] < 0.0 < doc["evidence"]["min_ade_gain_m"]
    assert rank_key(noisy, labels, 1, None)["winner"] == "kmeans"  # --no-evidence
    clear = [window(f"t{i}", 0.5, 0.4 - 0.01 * i) for i in range(4)]
    doc = rank_key(clear, labels, 1, "rids-tau0.2")
    assert doc["winner"] == "kmeans" and doc["evidence"]["lo_m"] > 0.0
    # a leader that misses more never replaces the fixed rank
    worse = [WindowScore("t", "t", "a", np.array([0.5, 0.4]), np.array([1.0, 2.5]))] * 3
    assert rank_key(worse, labels, 1, "rids-tau0.2")["winner"] is None


def test_centroid_anchors_come_with_their_medoids_and_reach_the_artifact(tmp_path: Path) -> None:
    from trajset_ros.build.cache import save_checked_npz, set_trajectories

    pool = generate_futures(2000, seed=6)
    med = registry.sample("kmeans", pool, 40, seed=2)
    cen = registry.sample("kmeans", pool, 40, seed=2, anchors="centroid")
    assert med.trajectories is None and cen.trajectories is not None
    assert cen.trajectories.shape == (40, 60, 2) and cen.info["anchors"] == "centroid"
    assert np.array_equal(med.indices, cen.indices)  # the same clustering, its medoids
    assert not np.allclose(cen.trajectories, pool[cen.indices])
    with pytest.raises(ValueError, match="anchors"):
        registry.sample("kmeans", pool, 40, seed=2, anchors="mean")
    # the builder's cache: rows follow the sorted indices, as every set is written
    path = tmp_path / "set.npz"
    rows = np.arange(3 * 60 * 2, dtype=np.float32).reshape(3, 60, 2)
    save_checked_npz(path, indices=np.array([5, 2, 9]), info=np.array("{}"), trajectories=rows)
    got = set_trajectories(str(tmp_path / "unused.npy"), path)
    assert np.array_equal(got, rows[[1, 0, 2]])
