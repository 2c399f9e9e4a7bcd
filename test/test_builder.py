"""The offline builder end to end: synthetic scenes plus the real AV2 fixture scenario.

Builds run for real (process pool, real files, av2-format scenes); the figures in the artifacts
are checked against independent computations (av2's own scenario loader for T_full, brute-force
numpy for LB.minADE, exact polygon containment for DAC). Resumability is tested by killing a
real ``trajset build`` process with SIGKILL and comparing the bytes of the finished artifacts
with those of an uninterrupted run.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from trajset_ros.build.builder import build
from trajset_ros.build.cache import CACHE_DIR_NAME
from trajset_ros.build.config import BuildConfig, BuildError
from trajset_ros.build.scan import load_index
from trajset_ros.build.score_sets import dac_sample
from trajset_ros.classify.settings import ClassifierSettings, ClassifierSettingsError
from trajset_ros.cli import main as cli
from trajset_ros.core.constants import CLUSTER_ALL, SCENE_UNKNOWN
from trajset_ros.report.claims import CLAIM_CHECKS, claims
from trajset_ros.report.computed_tables import size_label
from trajset_ros.report.records import load_build
from trajset_ros.report.writer import write_report
from trajset_ros.sets.artifacts import (
    MANIFEST_NAME,
    ArtifactError,
    load_manifest,
    load_set,
    save_set,
)
from trajset_ros.sets.clusters import ClusterScheme

REPO = Path(__file__).resolve().parents[1]
N_SYNTH = 36
N_SENSOR = 8
SIZES = (4, 8)
SAMPLERS = ("metric", "random", "random-threshold", "rids", "covernet")
BUILD_ARGS = [
    "--sizes",
    *map(str, SIZES),
    "--samplers",
    *SAMPLERS,
    "--taus",
    "0.2",
    "0.5",
    "--dac-scenes",
    "6",
    "--seed",
    "5",
    "--chunk-size",
    "6",
    "--clusters",
    "paper",
]


def _config(data: Path, out: Path, **kw: Any) -> BuildConfig:
    base: dict[str, Any] = dict(
        data_root=data,
        out=out,
        sizes=SIZES,
        samplers=SAMPLERS,
        taus=(0.2, 0.5),
        dac_scenes=6,
        seed=5,
        chunk_size=6,
        workers=2,
        progress=False,
        clusters=ClusterScheme.paper(),
    )
    base.update(kw)
    return BuildConfig(**base)


@pytest.fixture(scope="module")
def data_root(
    tmp_path_factory: pytest.TempPathFactory, fixture_scenario_dir: Path, fixture_sensor_log: Path
) -> Path:
    """Synthetic scenes, real data (the forecasting scenario, linked, and windows converted from
    the sensor log: real tracks on a real map) and two bad scenes."""
    root = tmp_path_factory.mktemp("av2")
    assert cli.main(["synth", str(root / "synth"), "--scenes", str(N_SYNTH), "--seed", "3"]) == 0
    sensor_args = ["--limit", str(N_SENSOR), "--map-radius", "80", "--stride", "30"]
    sensor_out = str(root / "sensor")
    assert (
        cli.main(["av2", "from-sensor-log", str(fixture_sensor_log), sensor_out, *sensor_args]) == 0
    )
    real = root / "real" / fixture_scenario_dir.name
    real.mkdir(parents=True)
    for f in fixture_scenario_dir.iterdir():
        (real / f.name).symlink_to(f)
    bad = root / "bad" / "deadbeef"
    bad.mkdir(parents=True)
    (bad / "scenario_deadbeef.parquet").write_bytes(b"not a parquet file")
    (bad / "log_map_archive_deadbeef.json").write_text("{}")
    nomap = root / "nomap" / "cafe"
    nomap.mkdir(parents=True)
    parquet = next(fixture_scenario_dir.glob("scenario_*.parquet"))
    (nomap / "scenario_cafe.parquet").symlink_to(parquet)
    return root


@pytest.fixture(scope="module")
def built(data_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sets")
    build(_config(data_root, out))
    return out


def _artifact_bytes(folder: Path) -> dict[str, bytes]:
    return {
        p.name: p.read_bytes()
        for p in sorted(folder.iterdir())
        if p.is_file() and p.name != CACHE_DIR_NAME
    }


def _cache_dir(out: Path, stage: str) -> Path:
    dirs = [p for p in (out / CACHE_DIR_NAME / stage).iterdir() if p.is_dir()]
    assert len(dirs) == 1
    return dirs[0]


def test_build_counts_and_manifest(built: Path, fixture_scenario_dir: Path) -> None:
    m = load_manifest(built)
    counts = m.info["dataset"]["scene_counts"]
    assert counts["found"] == N_SYNTH + N_SENSOR + 3
    assert counts["skipped_by_reason"]["bad_scenario_file"] == 1
    assert counts["skipped_by_reason"]["missing_map"] == 1
    assert counts["kept"] + counts["skipped"] == counts["found"]
    by_type = counts["by_scene_type"]
    assert sum(by_type.values()) == counts["kept"]
    assert counts["clusters"]["all"] == counts["kept"]
    served = m.load_served()
    assert set(served) == {"intersection", "non_intersection", "unknown"}
    assert served[SCENE_UNKNOWN].metadata["cluster"] == CLUSTER_ALL
    for scene_type, s in served.items():
        if scene_type != SCENE_UNKNOWN and by_type[scene_type] >= max(SIZES):
            assert s.metadata["cluster"] == scene_type
            assert s.metadata["sampler"] == "rids"
            # the largest K the pool has distinct futures for (standing cars share one future)
            skipped = m.info["skipped_sets"]
            assert s.size == max(
                k for k in SIZES if f"{s.name.rsplit('-k', 1)[0]}-k{k}" not in skipped
            )
    # The real scenario is in the index, tagged as the fixture README says (intersection).
    import pyarrow.parquet as pq

    table = pq.read_table(_cache_dir(built, "scan") / "scenes.parquet").to_pylist()
    real = [r for r in table if r["scenario_id"] == fixture_scenario_dir.name]
    assert len(real) == 1 and real[0]["scene_type"] == "intersection"
    assert real[0]["x"] == pytest.approx(-421.92, abs=0.01)


def test_tfull_matches_av2_loader(built: Path) -> None:
    """The cached T_full equals the focal futures read with av2's own loader."""
    import pyarrow.parquet as pq

    from trajset_ros.argoverse.reference import load_focal_track_av2
    from trajset_ros.core.geometry import to_actor_frame

    scan = _cache_dir(built, "scan")
    rows = [r for r in pq.read_table(scan / "scenes.parquet").to_pylist() if r["kept"]]
    tfull = np.load(scan / "tfull_all.npy")
    assert tfull.shape == (len(rows), 60, 2) and tfull.dtype == np.float32
    for i in range(0, len(rows), 7):
        track = load_focal_track_av2(Path(rows[i]["parquet_path"]))
        local = to_actor_frame(track.positions[50:], track.positions[49], track.headings[49])
        np.testing.assert_allclose(tfull[i], local, atol=1e-3)
    ni = np.load(scan / "tfull_intersection.npy")
    n_int = sum(r["scene_type"] == "intersection" for r in rows)
    assert ni.shape[0] == n_int


def _brute_lb(traj: np.ndarray, queries: np.ndarray) -> tuple[float, float, float]:
    d = np.linalg.norm(queries[:, None].astype(np.float64) - traj[None].astype(np.float64), axis=-1)
    ade = d.mean(-1)
    fde = d[..., -1]
    return float(ade.min(1).mean()), float(fde.min(1).mean()), float((fde.min(1) > 2.0).mean())


def _split_queries(built: Path, cluster: str) -> dict[str, np.ndarray]:  # type: ignore[type-arg]
    """A cluster's T_full split by ``scenes_used.json`` (independent of the build's split)."""
    scan = _cache_dir(built, "scan")
    index = load_index(scan)
    used = set(json.loads((built / "scenes_used.json").read_text())["scenario_ids"])
    rows = index.rows_of(cluster)
    in_sample = np.array([index.scenario_id[r] in used for r in rows], dtype=bool)
    tfull = np.load(scan / f"tfull_{cluster}.npy")
    return {"queries": tfull[in_sample], "holdout": tfull[~in_sample]}


def test_metrics_match_brute_force(built: Path) -> None:
    """In-sample and held-out LB metrics against brute force on the split of the scenes."""
    m = load_manifest(built)
    checked = {"queries": 0, "holdout": 0}
    for entry in m.sets.values():
        s = load_set(built / entry["file"])
        for part in ("queries", "holdout"):
            for q, got in s.metadata["metrics"][part].items():
                queries = _split_queries(built, q)[part]
                lb, lbf, miss = _brute_lb(s.trajectories, queries)
                assert got["lb_min_ade"] == pytest.approx(lb, rel=1e-4, abs=1e-5)
                assert got["lb_min_fde"] == pytest.approx(lbf, rel=1e-4, abs=1e-5)
                assert got["miss_rate"] == pytest.approx(miss, abs=1e-9)
                assert got["num_queries"] == queries.shape[0]
                checked[part] += 1
        assert s.metadata["pool_size"] == len(
            _split_queries(built, s.metadata["cluster"])["queries"]
        )
    assert checked["queries"] >= len(m.sets) and checked["holdout"] >= len(m.sets)


def test_dac_matches_exact_polygons_and_the_node(built: Path, data_root: Path) -> None:
    """DAC of the served sets on the same scene sample: exactly the share the node keeps
    (``AnchorService.answer`` on the scene's map and pose), and exactly the share inside the
    polygons (shapely, an independent computation)."""
    import pyarrow.parquet as pq
    from shapely import contains_xy
    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    from trajset_ros.argoverse.vector_map import VectorMap
    from trajset_ros.core.constants import SCENE_TYPES
    from trajset_ros.core.geometry import to_map_frame
    from trajset_ros.serve.anchor_service import AnchorService
    from trajset_ros.serve.query import TrackQuery
    from trajset_ros.serve.settings import ServiceSettings

    cfg = _config(data_root, built)
    scan = _cache_dir(built, "scan")
    rows = [r for r in pq.read_table(scan / "scenes.parquet").to_pylist() if r["kept"]]
    index = load_index(scan)
    m = load_manifest(built)
    checked = 0
    for s in {s.name: s for s in m.load_served().values()}.values():
        cluster = s.metadata["cluster"]
        sample = dac_sample(cfg, index, cluster)
        # The node serving this set whatever the scene type, pruning at the build's resolution
        # with the paper's strict rule (no margin; ``dac`` is the compliant share either way).
        service = AnchorService(
            dict.fromkeys(SCENE_TYPES, s),
            ServiceSettings(
                raster_resolution_m=cfg.dac_resolution_m,
                dac_margin_m=0.0,
                dac_off_road_unpruned=False,
            ),
        )
        node_vals, polygon_vals = [], []
        for r in sample:
            row = rows[int(r)]
            vmap = VectorMap.from_file(row["map_path"])
            service.install_map(service.build_map_state(vmap))
            ans = service.answer(TrackQuery("focal", "map", 0, row["x"], row["y"], row["heading"]))
            assert ans.valid and ans.dac is not None
            node_vals.append(ans.dac)
            area = unary_union([Polygon(p) for p in vmap.drivable_areas])
            placed = to_map_frame(s.trajectories, [row["x"], row["y"]], row["heading"])
            inside = contains_xy(area, placed[..., 0], placed[..., 1]).all(axis=1)
            polygon_vals.append(float(inside.mean()))
        service.close()
        got = s.metadata["metrics"]["dac"][cluster]
        assert got["n_scenes"] == len(sample)
        assert got["mean"] == float(np.mean(np.array(node_vals, dtype=np.float64)))
        assert got["mean"] == float(np.mean(np.array(polygon_vals, dtype=np.float64)))
        checked += len(sample)
    assert checked > 0


def test_rebuild_reuses_cache_and_is_byte_identical(built: Path, data_root: Path) -> None:
    before = _artifact_bytes(built)
    result = build(_config(data_root, built))
    assert all(result.times.reused.values())
    assert _artifact_bytes(built) == before


def test_changed_sizes_reuse_the_cache_and_match_a_fresh_build(
    built: Path, data_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sets"
    first = build(_config(data_root, out, sizes=(4,)))
    assert all(s.metadata["params"]["requested_size"] == 4 for s in first.sets.values())
    second = build(_config(data_root, out))
    assert second.times.reused["scan"]
    assert _artifact_bytes(out) == _artifact_bytes(built)


def test_damaged_set_file_is_refused_and_rebuilt(
    built: Path, data_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sets"
    shutil.copytree(built, out)
    good = _artifact_bytes(out)
    victim = sorted(out.glob("*.npz"))[0]
    victim.write_bytes(victim.read_bytes()[:100])  # as a non-atomic writer killed midway would
    with pytest.raises(ArtifactError, match=victim.name):
        load_build(out)
    build(_config(data_root, out))
    assert _artifact_bytes(out) == good


def _run_cli(args: list[str], **kw: Any) -> subprocess.Popen[str]:
    env = dict(os.environ)
    return subprocess.Popen(
        [sys.executable, "-m", "trajset_ros.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=REPO,
        **kw,
    )


def _kill_when(proc: subprocess.Popen[str], pred: Any, timeout: float = 90.0) -> str:
    """SIGKILL ``proc`` as soon as ``pred(stderr_so_far)`` holds; returns the stderr read."""
    assert proc.stderr is not None
    fd = proc.stderr.fileno()
    os.set_blocking(fd, False)
    seen = b""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            chunk = os.read(fd, 65536)
        except BlockingIOError:
            chunk = b""
        seen += chunk
        text = seen.decode(errors="replace")
        if pred(text):
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
            return text
        if proc.poll() is not None:
            raise AssertionError(f"the build ended before the kill point: {text[-2000:]}")
        time.sleep(0.002)
    proc.kill()
    raise AssertionError("kill point not reached")


@pytest.mark.parametrize("kill_at", ["scan", "sample", "evaluate"])
def test_killed_run_resumes_to_identical_bytes(
    built: Path, data_root: Path, tmp_path: Path, kill_at: str
) -> None:
    out = tmp_path / "sets"
    # Stage 1 is killed with its process pool running; later stages run in-process (cheaper).
    workers = "2" if kill_at == "scan" else "1"
    args = ["build", str(data_root), "--out", str(out), "--workers", workers, *BUILD_ARGS]
    proc = _run_cli(args)
    cache = out / CACHE_DIR_NAME
    # Kill inside a stage, once it has cached part of its results.
    partial = {
        "scan": "scan/*/chunks/chunk_*.npz",
        "sample": "sample/*/*.npz",
        "evaluate": "evaluate/*/lb/*.json",
    }[kill_at]

    def pred(_: str) -> bool:
        return any(cache.glob(partial))

    _kill_when(proc, pred)
    # The pool's workers die with the killed build.
    import psutil

    def strays() -> list[int]:
        found = []
        for p in psutil.process_iter(["cmdline"]):
            with contextlib.suppress(psutil.Error):
                if str(out) in " ".join(p.info["cmdline"] or []):
                    found.append(p.pid)
        return found

    deadline = time.monotonic() + 5.0
    while strays() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert strays() == []
    # Killed mid-build: no manifest, so the folder cannot be taken for a finished build.
    assert not (out / MANIFEST_NAME).exists()
    if kill_at == "scan":
        assert not any(cache.glob("scan/*/done.json"))
    if kill_at == "sample":
        assert len(list(cache.glob(partial))) < len(load_manifest(built).sets)
    done = subprocess.run(
        [sys.executable, "-m", "trajset_ros.cli", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    if kill_at != "scan":
        assert "reusing the cached scan" in done.stderr
    assert _artifact_bytes(out) == _artifact_bytes(built)


def test_other_format_version_is_refused(data_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "old"
    out.mkdir()
    (out / MANIFEST_NAME).write_text(json.dumps({"format_version": 0, "sets": {}, "serve": {}}))
    with pytest.raises(BuildError, match="--force"):
        build(_config(data_root, out, sizes=(4,), samplers=("random",)))
    # The command line names the problem and exits 2.
    proc = subprocess.run(
        [sys.executable, "-m", "trajset_ros.cli", "build", str(data_root), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert proc.returncode == 2 and "format_version 0" in proc.stderr
    result = build(_config(data_root, out, sizes=(4,), samplers=("random",), force=True))
    assert load_manifest(out).sets.keys() == result.sets.keys()


def test_set_file_of_other_version_is_refused(data_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "old"
    s = save_set(out / "x.npz", np.zeros((2, 60, 2), np.float32), {"cluster": "all"})
    meta = dict(s.metadata, format_version=99)
    np.savez(out / "x.npz", trajectories=s.trajectories, metadata=np.array(json.dumps(meta)))
    with pytest.raises(BuildError, match=r"x\.npz: format_version 99"):
        build(_config(data_root, out, sizes=(4,), samplers=("random",)))


def test_bad_options_are_refused(data_root: Path, tmp_path: Path) -> None:
    with pytest.raises(BuildError, match="sizes"):
        build(_config(data_root, tmp_path / "a", sizes=(0,)))
    with pytest.raises(BuildError, match="samplers"):
        build(_config(data_root, tmp_path / "a", samplers=("nope",)))
    with pytest.raises(BuildError, match="data root"):
        build(_config(tmp_path / "missing", tmp_path / "a"))
    with pytest.raises(BuildError, match="dac_resolution_m"):
        build(_config(data_root, tmp_path / "a", dac_resolution_m=0.0))
    with pytest.raises(BuildError, match="classifier"):
        build(_config(data_root, tmp_path / "a", classifier={"search_radius_m": 5.0}))
    with pytest.raises(ClassifierSettingsError, match="search_radius_m"):
        build(_config(data_root, tmp_path / "a", classifier=ClassifierSettings(-1.0)))
    # The command line refuses them at once (exit 2), naming the option or field.
    out = str(tmp_path / "a")
    assert cli.main(["build", str(data_root), "--out", out, "--dac-resolution", "0"]) == 2
    assert cli.main(["build", str(data_root), "--out", out, "--search-radius", "-1"]) == 2
    assert not (tmp_path / "a").exists()


def test_build_records_and_keys_every_classifier_field(data_root: Path, tmp_path: Path) -> None:
    """The command line takes every classifier field; each one changes the scan's cache key,
    and the sets and manifest record the settings the build clustered with."""
    out = tmp_path / "sets"
    base = ["build", str(data_root), "--out", str(out), "--workers", "1", "--no-progress"]
    base += ["--sizes", "4", "--samplers", "random", "--dac-scenes", "0"]
    variants = [
        ([], ClassifierSettings()),
        (["--search-radius", "6"], ClassifierSettings(search_radius_m=6.0)),
        (["--heading-threshold", "12"], ClassifierSettings(heading_threshold_deg=12.0)),
        (["--max-goal-distance", "50"], ClassifierSettings(max_goal_distance_m=50.0)),
        (["--dfs-roots", "all_candidates"], ClassifierSettings(dfs_roots="all_candidates")),
        (["--goal-horizon", "none"], ClassifierSettings(goal_horizon_s=None)),
        (["--goal-margin", "12"], ClassifierSettings(goal_margin_m=12.0)),
        (["--tag-rule", "first"], ClassifierSettings(tag_rule="first")),
        (
            ["--setting", "paper_unbounded", "--goal-margin", "3"],
            ClassifierSettings(goal_horizon_s=None, goal_margin_m=3.0),
        ),
    ]
    keys = []
    for flags, want in variants:
        assert cli.main([*base, *flags]) == 0
        keys.append(_cache_dir(out, "scan").name)
        m = load_manifest(out)
        assert m.info["build"]["classifier"] == want.to_dict()
        for entry in m.sets.values():
            assert load_set(out / entry["file"]).metadata["classifier"] == want.to_dict()
    assert len(set(keys)) == len(variants)


def test_dask_local_cluster_gives_the_same_bytes(
    built: Path, data_root: Path, tmp_path: Path
) -> None:
    distributed = pytest.importorskip("distributed")
    # A real scheduler and workers talking TCP on loopback (workers as threads of this process,
    # so they start fast).
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        out = tmp_path / "sets"
        build(_config(data_root, out, scheduler=cluster.scheduler_address))
    assert _artifact_bytes(out) == _artifact_bytes(built)


# ---- trajset report ----


@pytest.fixture(scope="module")
def report_dir(built: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    assert cli.main(["report", str(built), "--out", str(out)]) == 0
    return out


def test_report_files_exist(report_dir: Path) -> None:
    for name in ("report.md", "fig_served_sets.png", "fig_dac_vs_size.png"):
        assert (report_dir / name).stat().st_size > 0
    for t in ("table1", "table2", "table3", "table4", "claims", "metrics"):
        assert (report_dir / f"{t}.md").read_text().startswith("### ")
        assert (report_dir / f"{t}.csv").read_text().count("\n") >= 2
    for png in report_dir.glob("*.png"):
        with Image.open(png) as im:
            assert im.format == "PNG" and im.size[0] > 300


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_table2_holds_the_artifact_numbers(built: Path, report_dir: Path) -> None:
    m = load_manifest(built)
    sets = {n: load_set(built / e["file"]) for n, e in m.sets.items()}
    rows = _rows(report_dir / "table2.csv")
    assert rows
    for row in rows:
        tau = f"-tau{float(row['tau']):g}" if row["tau"] else ""
        name = f"{row['cluster']}-{row['method']}{tau}-k{row['set_size']}"
        meta = sets[name].metadata["metrics"]
        assert float(row["lb_min_ade"]) == pytest.approx(
            meta["queries"][row["cluster"]]["lb_min_ade"]
        )
        assert float(row["dac"]) == pytest.approx(meta["dac"][row["cluster"]]["mean"])
        full = f"all-{row['method']}{tau}-k{row['set_size']}"
        assert float(row["lb_min_ade_w_tfull"]) == pytest.approx(
            sets[full].metadata["metrics"]["queries"][row["cluster"]]["lb_min_ade"]
        )
    # The Markdown shows the same numbers, three decimals.
    md = (report_dir / "table2.md").read_text()
    assert f"{float(rows[0]['lb_min_ade']):.3f}" in md


def test_table4_after_threshold_is_the_set_size(built: Path, report_dir: Path) -> None:
    rows = _rows(report_dir / "table4.csv")
    for row in rows:
        k = int(row["set_size"])
        s = load_set(built / f"all-random-threshold-tau0.2-k{k}.npz")
        assert int(row["after_threshold"]) == s.size <= k
        assert float(row["removed_share"]) == pytest.approx(1 - s.size / k)
    md = (report_dir / "table1.md").read_text()
    assert size_label(rows[0] and int(rows[0]["set_size"])) in md


def test_claims_are_decided_from_the_numbers(built: Path, report_dir: Path) -> None:
    b = load_build(built)
    cs = claims(b)
    assert len(cs) == len(CLAIM_CHECKS)
    assert b.has_holdout() and all(c.held_out is not None for c in cs)
    # metric vs random LB.minADE recomputed here, on the held-out figures the claim is
    # decided on: every (cluster, size), beyond 2 SE of the difference (verdicts.NOISE_SE).
    outcomes = []
    for c in ("non_intersection", "intersection", "all"):
        for k in b.sizes():
            rm, rr = b.get(c, "metric", k), b.get(c, "random", k)
            if rm and rr:
                m, r = rm.holdout[c], rr.holdout[c]
                band = 2 * math.hypot(m["lb_min_ade_se"], r["lb_min_ade_se"])
                gap = r["lb_min_ade"] - m["lb_min_ade"]
                outcomes.append("pass" if gap > band else "fail" if gap < -band else "tie")
    (c,) = [c for c in cs if c.in_sample.claim.startswith("metric-driven sets beat Ran-Samp")]
    expected = (
        "too few to decide"
        if len(outcomes) < 4
        else "not held"
        if "fail" in outcomes
        else "tied"
        if "tie" in outcomes
        else "held"
    )
    assert c.decided.verdict == expected and c.decided.split == "held-out"
    assert f"{outcomes.count('pass')}/{len(outcomes)}" in c.decided.numbers
    text = (report_dir / "claims.md").read_text()
    for c in cs:
        assert c.decided.claim in text and c.in_sample.verdict in text


def test_size_label() -> None:
    assert [size_label(k) for k in (1000, 1500, 5000, 8, 250)] == ["1k", "1.5k", "5k", "8", "250"]
    assert not math.isnan(float("0"))


def test_report_of_a_missing_build_is_a_clear_error(tmp_path: Path) -> None:
    assert cli.main(["report", str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    with pytest.raises(ValueError, match="manifest"):
        write_report(tmp_path, tmp_path / "r")


# ---- state clusters (scene type x speed bin) ----

# One edge: each scene type splits into below / above 5 m/s, so that at k=8 one speed cluster
# of the fixture data is large enough and another is not.
STATE = ClusterScheme((5.0,))


@pytest.fixture(scope="module")
def built_state(data_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sets_state")
    build(_config(data_root, out, clusters=STATE))
    return out


def test_state_build_bins_by_speed_and_falls_back_to_the_parent(built_state: Path) -> None:
    m = load_manifest(built_state)
    assert m.scheme == STATE and m.clusters["scheme"] == "state"
    index = load_index(_cache_dir(built_state, "scan"))
    speeds, types = index.speed, np.asarray(index.scene_type)
    assert np.isfinite(speeds).all() and (speeds >= 0).all()
    tfull = np.load(_cache_dir(built_state, "scan") / "tfull_all.npy")
    counts = m.info["dataset"]["scene_counts"]["clusters"]
    held = m.info["build"]["holdout"]["by_cluster"]
    served_by = m.clusters["served_by"]
    own = fallback = 0
    for c in STATE.speed_clusters:
        base, label = STATE.split(c)
        low, high = STATE.speed_range(str(label))
        rows = np.flatnonzero((types == base) & (speeds >= low) & (speeds < high))
        assert counts[c] == len(rows)
        name = f"{c}-rids-tau0.2-k8"
        entry = served_by[c]
        if name in m.sets:  # its own set: trajectories are futures of its own scenes
            own += 1
            assert m.serve[c] == name and entry == {"set": name, "cluster": c, "fallback": None}
            s = load_set(built_state / m.sets[name]["file"])
            assert s.metadata["pool_size"] == len(rows) - held[c]
            mine = {t.tobytes() for t in tfull[rows]}
            assert all(t.tobytes() in mine for t in s.trajectories)
        else:  # not built (too small for k=8, or too few distinct futures for rids at tau):
            # its parent's set, and the manifest gives the builder's reason
            fallback += 1
            assert m.serve[c] == m.serve[base] == entry["set"]
            assert entry["cluster"] == base
            assert entry["fallback"] in m.info["skipped_sets"].values()
            size = int(entry["set"].rpartition("-k")[2])  # the parent's served size
            if len(rows) - held[c] < size:
                assert f"fewer than k={size}" in entry["fallback"]
    assert own and fallback


def test_state_build_keeps_the_paper_sets_and_tables(
    built: Path, built_state: Path, report_dir: Path, tmp_path: Path
) -> None:
    paper, state = load_manifest(built), load_manifest(built_state)
    for name, entry in paper.sets.items():  # M_0, M_1 and T_full sets: the same bytes
        assert state.sets[name]["sha256"] == entry["sha256"]
    assert all(state.serve[t] == paper.serve[t] for t in paper.serve)
    assert cli.main(["report", str(built_state), "--out", str(tmp_path)]) == 0
    for t in ("table1", "table2", "table3", "table4"):
        for ext in (".md", ".csv"):
            assert (tmp_path / f"{t}{ext}").read_text() == (report_dir / f"{t}{ext}").read_text()
    assert not (report_dir / "table2_clusters.csv").exists()
    rows = _rows(tmp_path / "table2_clusters.csv")
    sets = {n: load_set(built_state / e["file"]) for n, e in state.sets.items()}
    assert {r["cluster"] for r in rows} == set(STATE.speed_clusters)  # parents' rows at least
    for r in rows:
        tau = f"-tau{float(r['tau']):g}" if r["tau"] else ""
        parent = f"{r['parent']}-{r['method']}{tau}-k{r['set_size']}"
        if r["lb_min_ade_w_parent"]:
            want = sets[parent].metadata["metrics"]["queries"][r["cluster"]]["lb_min_ade"]
            assert float(r["lb_min_ade_w_parent"]) == pytest.approx(want)
        own = f"{r['cluster']}-{r['method']}{tau}-k{r['set_size']}"
        if own in sets:
            meta = sets[own].metadata["metrics"]
            assert float(r["lb_min_ade"]) == pytest.approx(
                meta["queries"][r["cluster"]]["lb_min_ade"]
            )


@pytest.mark.parametrize(
    ("field", "value", "flag"),
    [
        ("sizes", (0,), "--sizes"),
        ("samplers", ("nope",), "--samplers"),
        ("taus", (-1.0,), "--taus"),
        ("workers", 0, "--workers"),
        ("dac_scenes", -1, "--dac-scenes"),
        ("dac_resolution_m", 0.0, "--dac-resolution"),
        ("covernet_eps_m", 0.0, "--covernet-eps"),
        ("chunk_size", 0, "--chunk-size"),
        ("holdout_share", 1.0, "--holdout-share"),
        ("random_seeds", 0, "--random-seeds"),
        ("kmeans_anchors", "mean", "--kmeans-anchors"),
    ],
)
def test_the_config_names_the_field_and_the_cli_the_flag(
    data_root: Path, tmp_path: Path, field: str, value: Any, flag: str
) -> None:
    """Lower layers name the field; ``trajset build`` restates it with its flag."""
    from trajset_ros.build.config import BuildConfigError
    from trajset_ros.cli.argtypes import flag_error
    from trajset_ros.cli.build import BUILD_FLAGS

    with pytest.raises(BuildConfigError) as info:
        _config(data_root, tmp_path, **{field: value}).validate()
    assert info.value.field == field and str(info.value).startswith(f"{field}: ")
    assert "--" not in str(info.value)
    assert str(flag_error(info.value, BUILD_FLAGS)).startswith(f"{flag}: ")
