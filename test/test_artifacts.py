from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from trajset_ros.core.validation import TrajectoryArrayError
from trajset_ros.sets.artifacts import (
    ArtifactError,
    load_manifest,
    load_set,
    save_set,
    write_manifest,
)


def _traj(k: int, seed: int = 0) -> np.ndarray:  # type: ignore[type-arg]
    return np.random.default_rng(seed).normal(size=(k, 60, 2)).astype(np.float32)


def test_save_load_round_trip(tmp_path: Path) -> None:
    t = _traj(30)
    saved = save_set(tmp_path / "a.npz", t, {"cluster": "intersection", "sampler": "random"})
    loaded = load_set(tmp_path / "a.npz")
    np.testing.assert_array_equal(loaded.trajectories, t)
    assert loaded.metadata == saved.metadata
    assert loaded.metadata["size"] == 30 and loaded.metadata["format_version"] == 1
    assert not list(tmp_path.glob(".*tmp"))  # no temp file left behind


def test_manifest_serves_each_scene_type(tmp_path: Path) -> None:
    sets = {
        n: save_set(tmp_path / f"{n}.npz", _traj(5, i), {"cluster": n, "sampler": "rids"})
        for i, n in enumerate(["inter", "non", "all"])
    }
    write_manifest(
        tmp_path, sets, {"intersection": "inter", "non_intersection": "non", "unknown": "all"}
    )
    served = load_manifest(tmp_path).load_served()
    assert served["unknown"].name == "all"
    np.testing.assert_array_equal(served["intersection"].trajectories, sets["inter"].trajectories)


def test_corrupt_and_tampered_files_are_refused(tmp_path: Path) -> None:
    save_set(tmp_path / "a.npz", _traj(4), {})
    data = (tmp_path / "a.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ArtifactError, match=r"cut\.npz"):
        load_set(tmp_path / "cut.npz")
    t = _traj(4)
    np.savez(
        tmp_path / "tampered.npz",
        trajectories=t + 1,
        metadata=np.array(
            json.dumps(
                {
                    "format_version": 1,
                    "sha256": save_set(tmp_path / "b.npz", t, {}).metadata["sha256"],
                }
            )
        ),
    )
    with pytest.raises(ArtifactError, match="sha256"):
        load_set(tmp_path / "tampered.npz")
    np.savez(tmp_path / "v9.npz", trajectories=t, metadata=np.array('{"format_version": 9}'))
    with pytest.raises(ArtifactError, match="format_version 9"):
        load_set(tmp_path / "v9.npz")


def test_bad_sets_are_refused_before_writing(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryArrayError, match="expected 60 steps"):
        save_set(tmp_path / "x.npz", np.zeros((3, 59, 2)), {})
    with pytest.raises(TrajectoryArrayError, match="shape"):
        save_set(tmp_path / "x.npz", np.zeros((3, 60, 3)), {})
    with pytest.raises(TrajectoryArrayError, match="empty"):
        save_set(tmp_path / "x.npz", np.zeros((0, 60, 2)), {})
    bad = _traj(3)
    bad[1, 4, 0] = np.nan
    with pytest.raises(TrajectoryArrayError, match="NaN"):
        save_set(tmp_path / "x.npz", bad, {})
    with pytest.raises(TrajectoryArrayError, match="infinite"):  # beyond float32
        save_set(tmp_path / "x.npz", _traj(2).astype(np.float64) * 1e300, {})
    assert not (tmp_path / "x.npz").exists()


def test_manifest_with_missing_scene_type_is_refused(tmp_path: Path) -> None:
    (tmp_path / "manifest.json").write_text(
        json.dumps({"format_version": 1, "sets": {"a": {}}, "serve": {"intersection": "a"}})
    )
    with pytest.raises(ArtifactError, match=r"serve\.non_intersection"):
        load_manifest(tmp_path)


def _served_folder(tmp_path: Path) -> tuple[Path, dict]:  # type: ignore[type-arg]
    sets = {n: save_set(tmp_path / f"{n}.npz", _traj(3, i), {}) for i, n in enumerate("abc")}
    write_manifest(tmp_path, sets, {"intersection": "a", "non_intersection": "b", "unknown": "c"})
    return tmp_path, json.loads((tmp_path / "manifest.json").read_text())


@pytest.mark.parametrize("file", ["../x/evil.npz", "ABS", "./a.npz", "sub/a.npz", "", ".."])
def test_manifest_paths_must_stay_inside_the_folder(tmp_path: Path, file: str) -> None:
    root, doc = _served_folder(tmp_path / "sets")
    elsewhere = tmp_path / "x"
    elsewhere.mkdir()
    save_set(elsewhere / "evil.npz", _traj(3, 9), {})
    doc["sets"]["a"]["file"] = str(elsewhere / "evil.npz") if file == "ABS" else file
    (root / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(ArtifactError, match=r"sets\.a\.file: .* plain file name"):
        load_manifest(root)


def _malformed_docs(doc: dict) -> list[object]:  # type: ignore[type-arg]
    def with_(path: tuple[str, ...], value: object) -> object:
        d = json.loads(json.dumps(doc))
        target = d
        for k in path[:-1]:
            target = target[k]
        target[path[-1]] = value
        return d

    deep: object = 0
    for _ in range(50_000):
        deep = {"a": deep}
    return [
        [],
        "x",
        None,
        with_(("sets",), []),
        with_(("sets", "a"), 5),
        with_(("sets", "a", "file"), 7),
        with_(("sets", "a", "sha256"), None),
        with_(("sets", "a", "size"), "3"),
        with_(("serve", "unknown"), ["c"]),
        with_(("serve", "unknown"), {"c": 1}),
        with_(("info",), "text"),
        with_(("info",), deep),
        with_(("format_version",), 1e308),
    ]


def test_malformed_manifests_raise_only_artifact_error(tmp_path: Path) -> None:
    root, doc = _served_folder(tmp_path)
    for bad in _malformed_docs(doc):
        try:
            text = json.dumps(bad)
        except RecursionError:
            text = '{"a": ' * 50_000 + "0" + "}" * 50_000
        (root / "manifest.json").write_text(text)
        with pytest.raises(ArtifactError, match=r"manifest\.json"):
            load_manifest(root).load_served()


def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    import os

    os.mkfifo(tmp_path / "manifest.json")
    with pytest.raises(ArtifactError, match="not a regular file"):
        load_manifest(tmp_path)
    os.mkfifo(tmp_path / "s.npz")
    with pytest.raises(ArtifactError, match="not a regular file"):
        load_set(tmp_path / "s.npz")


def test_declared_shape_is_checked_before_the_data_is_read(tmp_path: Path) -> None:
    import tracemalloc

    meta = save_set(tmp_path / "ok.npz", _traj(3), {}).metadata
    big = np.zeros((300_000, 60, 2), np.float32)  # 144 MB declared, about 0.2 MB on disk
    np.savez_compressed(
        tmp_path / "bomb.npz", trajectories=big, metadata=np.array(json.dumps(meta))
    )
    del big
    tracemalloc.start()
    with pytest.raises(ArtifactError, match=r"bomb\.npz: trajectories: declared"):
        load_set(tmp_path / "bomb.npz")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20 * 2**20


def test_a_file_that_is_not_an_npz_is_named_as_such(tmp_path: Path) -> None:
    (tmp_path / "text.npz").write_text("hello\n" * 20)
    with open(tmp_path / "array.npz", "wb") as fh:
        np.save(fh, np.zeros(3))
    for name in ("text.npz", "array.npz"):
        with pytest.raises(ArtifactError, match="not a set artifact") as err:
            load_set(tmp_path / name)
        assert "pickled" not in str(err.value)
