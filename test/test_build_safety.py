"""A build never loses data (issue 16, items 1, 3, 4, 5, 16) and the paper's protocols (issue 14).

Real builds of a few synthetic AV2-format scenes (one worker, small sets): foreign files in the
output folder, a second build while one holds the folder, a damaged or tampered stage cache,
temp files a killed build left, a map without drivable area; then the held-out split, the
best-of-N random seeds and the sizes recorded per set.
"""

from __future__ import annotations

import fcntl
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from trajset_ros.argoverse.focal import SKIP_NO_DRIVABLE_AREA, SKIP_REASONS
from trajset_ros.argoverse.scan import read_scenario
from trajset_ros.argoverse.scenarios import find_scenarios
from trajset_ros.build.builder import build
from trajset_ros.build.cache import CACHE_DIR_NAME
from trajset_ros.build.config import BuildConfig, BuildError
from trajset_ros.build.sampling_pools import degenerate_warnings
from trajset_ros.cli import main as cli
from trajset_ros.sets.artifacts import load_manifest, load_set
from trajset_ros.sets.clusters import ClusterScheme
from trajset_ros.sets.metrics import set_metrics
from trajset_ros.sets.registry import sample

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synth")
    assert cli.main(["synth", str(root), "--scenes", "30", "--seed", "4"]) == 0
    return root


def _config(data: Path, out: Path, **kw: Any) -> BuildConfig:
    base: dict[str, Any] = dict(
        data_root=data,
        out=out,
        sizes=(3,),
        samplers=("random", "rids"),
        taus=(0.2,),
        dac_scenes=2,
        workers=1,
        chunk_size=8,
        progress=False,
        clusters=ClusterScheme.paper(),  # the state scheme: test_builder.py
    )
    base.update(kw)
    return BuildConfig(**base)


def _sets(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.npz"))}


@pytest.fixture(scope="module")
def reference(data: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ref")
    build(_config(data, out))
    return out


def _stage(out: Path, stage: str) -> Path:
    (d,) = [p for p in (out / CACHE_DIR_NAME / stage).iterdir() if p.is_dir()]
    return d


def test_foreign_files_are_never_removed_or_replaced(
    data: Path, reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sets"
    out.mkdir()
    np.savez(out / "my_model_weights.npz", w=np.arange(5.0))
    (out / "notes.npz").write_bytes(b"\x00garbage" * 50)
    other = next(iter(_sets(reference)))
    shutil.copy(reference / other, out / "from_another_build.npz")
    foreign = {p.name: p.read_bytes() for p in out.iterdir()}
    build(_config(data, out, sizes=(3, 4)))
    build(_config(data, out))  # drops its own k=4 sets, nothing else
    assert {n: (out / n).read_bytes() for n in foreign} == foreign
    assert not list(out.glob("*-k4.npz"))
    assert "notes.npz: not a set artifact written by a build; left alone" in capsys.readouterr().err
    # A foreign file where this build would write: refused, never replaced.
    victim = out / "all-random-k5.npz"
    victim.write_bytes(b"my data")
    with pytest.raises(BuildError, match="would replace a file it did not write"):
        build(_config(data, out, sizes=(5,), force=True))
    assert victim.read_bytes() == b"my data"


def test_a_second_build_into_the_folder_is_refused(data: Path, tmp_path: Path) -> None:
    out = tmp_path / "sets"
    out.mkdir()
    with open(out / ".trajset_build.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running build holds it
        proc = subprocess.run(
            [sys.executable, "-m", "trajset_ros.cli", "build", str(data), "--out", str(out)],
            capture_output=True,
            text=True,
            cwd=REPO,
            timeout=120,
        )
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "another trajset build is writing to this folder" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (out / "manifest.json").exists()


def _truncate(p: Path) -> None:
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


def _garble(p: Path) -> None:
    b = bytearray(p.read_bytes())
    b[len(b) // 2 : len(b) // 2 + 32] = b"\xff" * 32
    p.write_bytes(bytes(b))


def _tamper_npy(p: Path) -> None:
    np.save(p, np.load(p) * 0.5)


@pytest.mark.parametrize(
    ("stage", "name", "damage"),
    [
        ("scan", "tfull_all.npy", _truncate),
        ("scan", "scenes.parquet", _garble),
        ("scan", "tfull_all.npy", _tamper_npy),
        ("sample", "pool_all.npy", _tamper_npy),
    ],
)
def test_damaged_cache_is_recomputed(
    data: Path, reference: Path, tmp_path: Path, stage: str, name: str, damage: Any
) -> None:
    out = tmp_path / "sets"
    shutil.copytree(reference, out)
    damage(_stage(out, stage) / name)
    build(_config(data, out))
    assert _sets(out) == _sets(reference)
    assert (out / "manifest.json").read_bytes() == (reference / "manifest.json").read_bytes()


def test_tampered_sampled_set_is_recomputed(data: Path, reference: Path, tmp_path: Path) -> None:
    out = tmp_path / "sets"
    shutil.copytree(reference, out)
    victim = _stage(out, "sample") / "all-random-k3.npz"
    with np.load(victim) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["indices"] = np.arange(3, dtype=np.int64)
    np.savez(victim, **arrays)
    build(_config(data, out))
    assert _sets(out) == _sets(reference)


def test_the_good_manifest_survives_a_failed_write(
    data: Path, reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "sets"
    shutil.copytree(reference, out)
    good = (out / "manifest.json").read_bytes()

    def full_disk(*args: Any, **kw: Any) -> Any:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("trajset_ros.build.write.save_set", full_disk)
    with pytest.raises(OSError, match="No space"):
        build(_config(data, out, sizes=(3, 4)))
    assert (out / "manifest.json").read_bytes() == good
    load_manifest(out).load_served()


def test_temp_files_of_a_killed_build_are_removed(
    data: Path, reference: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sets"
    shutil.copytree(reference, out)
    ours = [
        out / ".manifest.json.x1y2z3.tmp",
        out / ".all-random-k3.npz.abc.tmp",
        _stage(out, "scan") / ".tfull_all.npy.q.tmp",
    ]
    foreign = out / ".my_notes.txt.tmp"
    for p in [*ours, foreign]:
        p.write_bytes(b"partial")
    build(_config(data, out))
    assert not any(p.exists() for p in ours)
    assert foreign.read_bytes() == b"partial"


def test_a_map_without_drivable_area_is_skipped(fixture_scenario_dir: Path, tmp_path: Path) -> None:
    scene = tmp_path / fixture_scenario_dir.name
    shutil.copytree(fixture_scenario_dir, scene)
    (files,) = find_scenarios(scene)
    assert read_scenario(files).kept
    doc = json.loads(files.map_path.read_text())
    doc["drivable_areas"] = {}
    files.map_path.write_text(json.dumps(doc))
    record = read_scenario(files)
    assert record.skip_reason == SKIP_NO_DRIVABLE_AREA in SKIP_REASONS
    assert record.error is not None and files.map_path.name in record.error


def test_holdout_split_and_recorded_sizes(reference: Path) -> None:
    m = load_manifest(reference)
    build_info = m.info["build"]
    holdout = build_info["holdout"]
    assert holdout["share"] == 0.2 and holdout["scenes"] > 0
    used = json.loads((reference / "scenes_used.json").read_text())["scenario_ids"]
    counts = m.info["dataset"]["scene_counts"]
    assert len(used) + holdout["scenes"] == counts["kept"]
    assert build_info["scenes"]["scenarios"] == len(used)
    for name, entry in m.sets.items():
        s = load_set(reference / entry["file"])
        meta = s.metadata
        assert meta["requested_size"] == entry["requested_size"] == 3 and meta["size"] == s.size
        assert meta["pool_size"] == meta["metrics"]["queries"][meta["cluster"]]["num_queries"]
        assert meta["protocol"] == {"random_seeds": 1}
        assert meta["metrics"]["holdout"][meta["cluster"]]["num_queries"] > 0, name


def test_no_holdout_is_the_papers_build(data: Path, tmp_path: Path) -> None:
    result = build(_config(data, tmp_path / "sets", holdout_share=0.0))
    assert (
        len(json.loads((tmp_path / "sets" / "scenes_used.json").read_text())["scenario_ids"])
        == (result.counts["kept"])
    )
    for s in result.sets.values():
        assert s.metadata["metrics"]["holdout"] == {}
        assert s.metadata["pool_size"] == result.counts["clusters"][s.metadata["cluster"]]


def test_best_of_n_random_seeds(data: Path, tmp_path: Path) -> None:
    result = build(_config(data, tmp_path / "sets", random_seeds=3, holdout_share=0.0))
    pool = np.load(_stage(tmp_path / "sets", "scan") / "tfull_all.npy")
    s = result.sets["all-random-k3"]
    protocol = s.metadata["protocol"]
    assert protocol["random_seeds"] == 3 and len(protocol["lb_min_ade_by_seed"]) == 3
    ades = protocol["lb_min_ade_by_seed"]
    assert min(ades) == pytest.approx(s.metadata["metrics"]["queries"]["all"]["lb_min_ade"])
    redrawn = sample("random", pool, 3, protocol["chosen_seed"])
    np.testing.assert_array_equal(s.trajectories, pool[np.sort(redrawn.indices)])
    assert s.metadata["seed"] == protocol["chosen_seed"]
    for seed, ade in [(protocol["chosen_seed"], min(ades))]:
        drawn = pool[np.sort(sample("random", pool, 3, seed).indices)]
        assert float(set_metrics(drawn, pool).lb_min_ade) == pytest.approx(ade)
    assert protocol["spread_pct"] == pytest.approx(100 * (max(ades) - min(ades)) / min(ades))


def test_degenerate_sizes_are_warned(data: Path, tmp_path: Path) -> None:
    lines = degenerate_warnings([2, 6, 20], {"intersection": 10, "non_intersection": 30, "all": 40})
    assert lines == [
        "warning: non_intersection k=20: more than half of its pool of 30 trajectories "
        "(fewer than 2k=40 queries): its in-sample LB figures are degenerate",
        "warning: intersection k=6: more than half of its pool of 10 trajectories "
        "(fewer than 2k=12 queries): its in-sample LB figures are degenerate",
        "warning: intersection k=20: larger than its pool of 10 trajectories: not built",
    ]
    result = build(_config(data, tmp_path / "sets", sizes=(12,)))
    assert result.warnings and all("k=12" in w for w in result.warnings)


def test_options_are_checked(data: Path, tmp_path: Path) -> None:
    with pytest.raises(BuildError, match="holdout_share"):
        _config(data, tmp_path, holdout_share=1.0)
    with pytest.raises(BuildError, match="random_seeds"):
        _config(data, tmp_path, random_seeds=0)
