from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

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
    with pytest.raises(ValueError, match="shape"):
        save_set(tmp_path / "x.npz", np.zeros((3, 59, 2)), {})
    with pytest.raises(ValueError, match="empty"):
        save_set(tmp_path / "x.npz", np.zeros((0, 60, 2)), {})
    bad = _traj(3)
    bad[1, 4, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        save_set(tmp_path / "x.npz", bad, {})
    assert not (tmp_path / "x.npz").exists()


def test_manifest_with_missing_scene_type_is_refused(tmp_path: Path) -> None:
    (tmp_path / "manifest.json").write_text(
        json.dumps({"format_version": 1, "sets": {"a": {}}, "serve": {"intersection": "a"}})
    )
    with pytest.raises(ArtifactError, match=r"serve\.non_intersection"):
        load_manifest(tmp_path)
