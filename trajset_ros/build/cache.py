"""The stage cache under ``SETS_DIR/.trajset_build/``: keys, reading, verification, pruning.

Each stage keeps its results in ``<stage>/<key>/``, the key a hash of everything the stage
depends on (:func:`stage_dir`); folders of other keys (an older configuration) are removed.
Every cached file carries the sha256 of its content, recorded when it was written
(:func:`save_checked_npz`, :func:`write_checked_json`, :func:`file_record`); a file that is
missing, unreadable or whose content no longer matches reads as None and is recomputed, with
one log line naming it (a missing file is recomputed silently): the cache is only a cache. Only
regular files are read or replaced (:func:`cache_file`): anything else in a cache file's place
(a FIFO would block the reader forever, a folder would fail every write) is removed from the
cache folder, which the builder owns, with one line naming the path, and recomputed. A cache
written by another :data:`CACHE_VERSION` is dropped as a whole.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import zipfile
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.build.config import BuildError
from trajset_ros.build.progress import log
from trajset_ros.build.specs import stable_hash
from trajset_ros.core.array_types import NDArrayFloat32, NDArrayInt
from trajset_ros.core.atomic_io import save_npz_atomic, write_json_atomic
from trajset_ros.sets.artifacts import FORMAT_VERSION

CACHE_DIR_NAME: Final[str] = ".trajset_build"
# 3: stage 1 keyed on every classifier field; DAC by the node's exact definition.
# 4: checksums on every cached file; log ids and the no_drivable_area skip in stage 1;
#    held-out scenes and best-of-N random seeds in stages 2 and 3.
CACHE_VERSION: Final[int] = 4
KEY_LENGTH: Final[int] = 20
MARKER_NAME: Final[str] = "cache.json"
CHECKSUM_KEY: Final[str] = "_sha256"
HASH_CHUNK: Final[int] = 1 << 20


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a regular file"


def cache_file(path: Path) -> bool:
    """Whether ``path`` is a regular file to read; anything else there is removed (module doc).

    Returns:
        True for a regular file; False when missing, or when something else was there (then it
        is gone, with one log line naming it, and the caller recomputes).
    """
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    except OSError as exc:
        log(f"{path}: cached file unreadable ({exc.strerror or exc}): recomputed")
        return False
    if stat.S_ISREG(st.st_mode):
        return True
    kind = _kind(st.st_mode)
    try:
        if stat.S_ISDIR(st.st_mode):
            shutil.rmtree(path)
        else:
            path.unlink()
    except OSError as exc:
        raise BuildError(
            f"{path}: {kind} in place of a cached file, and it cannot be removed "
            f"({exc.strerror or exc}); remove it and run again"
        ) from None
    log(f"{path}: {kind} in place of a cached file: removed, recomputed")
    return False


def read_json(path: Path, cached: bool = True) -> Any:
    """A JSON document, or None when missing or unreadable (never blocks on a FIFO).

    Args:
        path: the file.
        cached: a file of the cache (:func:`cache_file`: a damaged or foreign one is logged
            and recomputed); False for a file of the output folder, where anything but a
            regular file is refused with a :class:`BuildError` naming it.
    """
    if cached:
        if not cache_file(path):
            return None
    else:
        try:
            mode = os.lstat(path).st_mode
        except OSError:
            return None
        if not stat.S_ISREG(mode):
            raise BuildError(f"{path}: {_kind(mode)}, not a regular file: remove it or move it")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        if cached:
            log(f"{path}: cached file unreadable ({_why(exc)}): recomputed")
        return None


def _why(exc: BaseException) -> str:
    text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
    return f"{type(exc).__name__}: {text}"[:160]


def _arrays_sha256(arrays: dict[str, Any]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        arr = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{arr.dtype.str}|{arr.shape}|".encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def save_checked_npz(path: Path, **arrays: Any) -> None:
    """Write named arrays as an ``.npz`` with the sha256 of their content (atomic)."""
    save_npz_atomic(path, **arrays, **{CHECKSUM_KEY: np.array(_arrays_sha256(arrays))})


def load_npz(path: Path) -> dict[str, Any] | None:
    """A cached npz as a dict, or None when missing, unreadable or not matching its checksum."""
    if not cache_file(path):
        return None
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, KeyError, AttributeError, zipfile.BadZipFile) as exc:
        log(f"{path}: cached file unreadable ({_why(exc)}): recomputed")
        return None
    recorded = arrays.pop(CHECKSUM_KEY, None)
    if recorded is None or str(recorded) != _arrays_sha256(arrays):
        log(f"{path}: cached file does not match its checksum: recomputed")
        return None
    return arrays


def write_checked_json(path: Path, doc: Any) -> None:
    """Write a JSON document with the sha256 of its canonical form (atomic)."""
    write_json_atomic(path, {"sha256": _doc_sha256(doc), "doc": doc})


def read_checked_json(path: Path) -> Any:
    """A document of :func:`write_checked_json`, or None (missing, unreadable, tampered)."""
    wrapped = read_json(path)
    if wrapped is None:
        return None
    if not isinstance(wrapped, dict) or "doc" not in wrapped:
        log(f"{path}: cached file is not a checked document: recomputed")
        return None
    if wrapped.get("sha256") != _doc_sha256(wrapped["doc"]):
        log(f"{path}: cached file does not match its checksum: recomputed")
        return None
    return wrapped["doc"]


def _doc_sha256(doc: Any) -> str:
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def file_sha256(path: Path) -> str:
    """sha256 of a file's bytes (read in chunks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(HASH_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def file_record(folder: Path, names: list[str]) -> dict[str, dict[str, Any]]:
    """Size and sha256 of files in a folder, to verify them when reused (:func:`bad_files`)."""
    out: dict[str, dict[str, Any]] = {}
    for name in names:
        p = folder / name
        out[name] = {"size": p.stat().st_size, "sha256": file_sha256(p)}
    return out


def bad_files(folder: Path, record: Any) -> list[str]:
    """Files of a :func:`file_record` that are missing or changed (with why), or all if bad."""
    if not isinstance(record, dict) or not record:
        return ["(no checksum record)"]
    bad: list[str] = []
    for name, want in sorted(record.items()):
        p = folder / name
        try:
            if not cache_file(p):
                bad.append(f"{name} (missing or not a regular file)")
                continue
            size = p.stat().st_size
            if not isinstance(want, dict) or size != want.get("size"):
                bad.append(f"{name} (size {size}, recorded {want.get('size')})")
            elif file_sha256(p) != want.get("sha256"):
                bad.append(f"{name} (sha256 differs from the one recorded)")
        except OSError as exc:
            bad.append(f"{name} ({exc.strerror or exc})")
    return bad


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


_POOL_MEMO: dict[tuple[str, int, int, int], NDArrayFloat32] = {}


def cached_pool(path: str) -> NDArrayFloat32:
    """A cluster's pool (``tfull_<cluster>.npy``, ...), memory-mapped once per process and file.

    Raises:
        BuildError: the file is gone or unreadable (the message names it).
    """
    if not cache_file(Path(path)):
        raise BuildError(f"{path}: cached pool missing or not a regular file; run again")
    try:
        st = os.stat(path)
    except OSError as exc:
        raise BuildError(f"{path}: cached pool missing ({exc.strerror}); run again") from None
    memo_key = (path, st.st_ino, st.st_size, st.st_mtime_ns)
    arr = _POOL_MEMO.get(memo_key)
    if arr is None:
        try:
            arr = np.load(path, mmap_mode="r", allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise BuildError(f"{path}: cached T_full unreadable ({exc}); run again") from None
        _POOL_MEMO[memo_key] = arr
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
    """(K, 60, 2) float32 trajectories of a sampled set, in T_full order (as written).

    A set whose anchors are not pool members (``kmeans`` centroids) cached them beside their
    nearest members' indices: they come in the order of those indices.
    """
    cached = load_npz(indices_path)
    if cached is not None and "trajectories" in cached:
        order = np.argsort(np.asarray(cached["indices"], dtype=np.int64), kind="stable")
        return np.ascontiguousarray(np.asarray(cached["trajectories"], np.float32)[order])
    return np.ascontiguousarray(cached_pool(pool_path)[sampled_set(indices_path)[0]])
