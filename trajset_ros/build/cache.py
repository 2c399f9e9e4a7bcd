"""The stage cache under ``SETS_DIR/.trajset_build/``: keys, reading, verification, pruning.

Each stage keeps its results in ``<stage>/<key>/``, the key a hash of everything the stage
depends on (:func:`stage_dir`); folders of other keys (an older configuration) are removed.
A file that is missing or unreadable reads as None and is recomputed: the cache is only a
cache. A cache written by another :data:`CACHE_VERSION` is dropped as a whole.
"""

from __future__ import annotations

import json
import shutil
import zipfile
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.build.config import BuildError
from trajset_ros.build.progress import log
from trajset_ros.build.specs import stable_hash
from trajset_ros.core.array_types import NDArrayFloat32, NDArrayInt
from trajset_ros.core.atomic_io import write_json_atomic
from trajset_ros.sets.artifacts import FORMAT_VERSION

CACHE_DIR_NAME: Final[str] = ".trajset_build"
# 3: stage 1 keyed on every classifier field; DAC by the node's exact definition.
CACHE_VERSION: Final[int] = 3
KEY_LENGTH: Final[int] = 20
MARKER_NAME: Final[str] = "cache.json"


def read_json(path: Path) -> Any:
    """A cached JSON document, or None when missing or unreadable."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def load_npz(path: Path) -> dict[str, Any] | None:
    """A cached npz as a dict, or None when missing or unreadable (then it is recomputed)."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
        return None


def stage_key(*parts: Any) -> str:
    """The cache key of a stage: a hash of everything its results depend on."""
    return stable_hash(*parts)[:KEY_LENGTH]


def stage_dir(cache: Path, stage: str, key: str) -> Path:
    """``cache/stage/key`` (created); cached results of other keys of the stage are removed."""
    path = cache / stage / key
    parent = path.parent
    if parent.is_dir():
        for p in parent.iterdir():
            if p.is_dir() and p.name != key:
                shutil.rmtree(p, ignore_errors=True)
    path.mkdir(parents=True, exist_ok=True)
    return path


def open_cache(cache: Path) -> None:
    """Drop a cache of another :data:`CACHE_VERSION`, then (re)create and stamp the folder."""
    doc = read_json(cache / MARKER_NAME)
    if (cache / MARKER_NAME).exists():
        version = doc.get("cache_version") if isinstance(doc, dict) else None
        if version != CACHE_VERSION:
            log(f"{CACHE_DIR_NAME}: cache_version {version!r} is not {CACHE_VERSION}: dropped")
            shutil.rmtree(cache, ignore_errors=True)
    cache.mkdir(parents=True, exist_ok=True)
    write_json_atomic(
        cache / MARKER_NAME, {"cache_version": CACHE_VERSION, "format_version": FORMAT_VERSION}
    )


_POOL_MEMO: dict[str, NDArrayFloat32] = {}


def cached_pool(path: str) -> NDArrayFloat32:
    """A cluster's T_full ``tfull_<cluster>.npy``, memory-mapped once per process."""
    arr = _POOL_MEMO.get(path)
    if arr is None:
        arr = np.load(path, mmap_mode="r", allow_pickle=False)
        _POOL_MEMO[path] = arr
    return arr


def sampled_set(path: Path) -> tuple[NDArrayInt, dict[str, Any]]:
    """A set sampled by stage 2: (K,) int64 sorted indices into its T_full, and its info.

    Raises:
        BuildError: the cached set is gone or unreadable (stage 2 wrote it).
    """
    cached = load_npz(path)
    if cached is None or "indices" not in cached:
        raise BuildError(f"{path}: cached set indices vanished")
    info = json.loads(str(cached["info"])) if "info" in cached else {}
    return np.sort(np.asarray(cached["indices"], dtype=np.int64)), info


def set_trajectories(pool_path: str, indices_path: Path) -> NDArrayFloat32:
    """(K, 60, 2) float32 trajectories of a sampled set, in T_full order (as written)."""
    return np.ascontiguousarray(cached_pool(pool_path)[sampled_set(indices_path)[0]])
