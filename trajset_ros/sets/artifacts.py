"""Versioned set artifacts and the manifest (SPEC section 5).

One ``.npz`` file per set (no pickle) holds ``trajectories`` (K, 60, 2) float32 in the actor frame
and ``metadata`` (a JSON document stored as a 0-d unicode array). ``manifest.json`` in the same
folder lists the sets and names the one to serve per serve key (each scene type, with the set
sampled from T_full as the fallback for ``unknown``, and each speed cluster of a ``state``
build), and records the cluster scheme (``trajset_ros.sets.clusters``) and which cluster serves
which key; a manifest without that record is a two-cluster (``paper``) one. Writes are atomic
(temporary file, fsync, rename); loading verifies the format version and the sha256 of the
array and refuses a bad file with an error that names it.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import stat
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat32
from trajset_ros.core.atomic_io import atomic_write_bytes, write_json_atomic
from trajset_ros.core.budget import Budget, over_budget
from trajset_ros.core.constants import NUM_FUTURE_STEPS
from trajset_ros.core.errors import TrajsetError
from trajset_ros.core.validation import check_trajectories
from trajset_ros.sets.clusters import ClusterScheme, ClusterSchemeError

FORMAT_VERSION: Final[int] = 1
MANIFEST_NAME: Final[str] = "manifest.json"
SET_SUFFIX: Final[str] = ".npz"
# Bounds checked before anything is read: a malformed or hostile file is refused, not loaded.
MAX_SET_SIZE: Final[int] = 200_000  # anchors (96 MB of float32)
MAX_SET_FILE_BYTES: Final[int] = Budget().set_file  # the default; the budget in force rules
MAX_METADATA_CHARS: Final[int] = 1 << 22
MAX_MANIFEST_BYTES: Final[int] = Budget().manifest  # the default; the budget in force rules


class ArtifactError(TrajsetError):
    """A set artifact or manifest that cannot be used; the message names the file."""


@dataclass(frozen=True)
class TrajectorySet:
    """An anchor trajectory set.

    Attributes:
        name: the set's name (its file stem).
        trajectories: (K, 60, 2) float32 anchors in the actor frame.
        metadata: cluster, sampler and parameters, seed, size, source, metrics, sha256, ...
    """

    name: str
    trajectories: NDArrayFloat32
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Number of anchors K."""
        return int(self.trajectories.shape[0])


@dataclass(frozen=True)
class Manifest:
    """The sets of an output folder and which one to serve per scene type.

    Attributes:
        root: the folder holding the manifest and the set files.
        sets: entry per set name (``file``, ``cluster``, ``sampler``, ``size``, ``sha256``, ...).
        serve: set name per serve key (``intersection``, ``non_intersection``, ``unknown``, and
            the speed clusters of a ``state`` build).
        info: other manifest fields (dataset description, scene counts, build parameters).
        clusters: the cluster scheme's record and ``served_by`` (cluster -> the set serving it,
            its cluster, the fallback reason); empty for a two-cluster manifest.
    """

    root: Path
    sets: dict[str, dict[str, Any]]
    serve: dict[str, str]
    info: dict[str, Any] = field(default_factory=dict)
    clusters: dict[str, Any] = field(default_factory=dict)

    @property
    def scheme(self) -> ClusterScheme:
        """The manifest's cluster scheme (``paper`` when none is recorded)."""
        return ClusterScheme.from_dict(self.clusters or None)

    def load_served(self) -> dict[str, TrajectorySet]:
        """Load the set served for each serve key (each file read once).

        Returns:
            Serve key -> set.

        Raises:
            ArtifactError: a missing, corrupt or mismatching set file.
        """
        cache: dict[str, TrajectorySet] = {}
        out: dict[str, TrajectorySet] = {}
        for scene_type, name in self.serve.items():
            if name not in cache:
                entry = self.sets[name]
                _check_entry(self.root / MANIFEST_NAME, name, entry)
                loaded = load_set(self.root / entry["file"])
                if loaded.metadata.get("sha256") != entry.get("sha256"):
                    raise ArtifactError(
                        f"{self.root / entry['file']}: sha256 differs from {MANIFEST_NAME}"
                    )
                cache[name] = loaded
            out[scene_type] = cache[name]
        return out


def trajectories_sha256(trajectories: NDArrayFloat32) -> str:
    """sha256 of the C-contiguous float32 bytes of a (K, 60, 2) array."""
    return hashlib.sha256(
        np.ascontiguousarray(trajectories, dtype=np.float32).tobytes()
    ).hexdigest()


def validate_trajectories(trajectories: Any, name: str = "trajectories") -> NDArrayFloat32:
    """Check and convert a set to (K, 60, 2) finite float32 (``core.validation``'s rule).

    Args:
        trajectories: array-like (K, 60, 2).
        name: argument name for the error message.

    Returns:
        The set as C-contiguous float32.

    Raises:
        TrajectoryArrayError: not numeric, wrong shape, empty, or non-finite values.
    """
    out: NDArrayFloat32 = check_trajectories(
        name, trajectories, num_steps=NUM_FUTURE_STEPS, dtype=np.float32
    )
    return out


def save_set(path: Path | str, trajectories: Any, metadata: Mapping[str, Any]) -> TrajectorySet:
    """Write one set artifact atomically.

    Args:
        path: destination ``.npz`` file.
        trajectories: (K, 60, 2) anchors in the actor frame.
        metadata: JSON-serializable metadata; ``format_version``, ``size`` and ``sha256`` are
            filled in here.

    Returns:
        The set as written.
    """
    p = Path(path)
    traj = validate_trajectories(trajectories)
    meta = dict(metadata)
    meta.update(
        format_version=FORMAT_VERSION,
        size=int(traj.shape[0]),
        sha256=trajectories_sha256(traj),
    )
    buf = io.BytesIO()
    np.savez(buf, trajectories=traj, metadata=np.array(json.dumps(meta, sort_keys=True)))
    atomic_write_bytes(p, buf.getvalue())
    return TrajectorySet(name=p.stem, trajectories=traj, metadata=meta)


def load_set(path: Path | str) -> TrajectorySet:
    """Read and verify one set artifact.

    The file must be a regular file holding a zip archive with ``metadata`` (a JSON object of
    at most :data:`MAX_METADATA_CHARS`) and ``trajectories``, whose declared shape (read from
    its npy header before any data) must be (K, 60, 2) float32 with K the metadata's ``size``
    and at most :data:`MAX_SET_SIZE`; then the array's sha256 must match the metadata's.

    Args:
        path: the ``.npz`` file.

    Returns:
        The set.

    Raises:
        ArtifactError: anything else (the message names the file and the field).
    """
    p = Path(path)
    _require_regular_file(p, "set_file")
    try:
        with zipfile.ZipFile(p) as zf:
            meta_text = _read_member(p, zf, "metadata", None, MAX_METADATA_CHARS)
            try:
                meta = json.loads(str(meta_text))
            except (ValueError, RecursionError) as exc:
                raise ArtifactError(f"{p}: metadata: not a JSON document: {exc}") from None
            _check_document(p, meta, "metadata must be")
            size = meta.get("size")
            if size is not None and (
                isinstance(size, bool) or not isinstance(size, int) or not 1 <= size <= MAX_SET_SIZE
            ):
                raise ArtifactError(
                    f"{p}: metadata.size: a set size in [1, {MAX_SET_SIZE}] needed, got {size!r}"
                )
            traj = _read_member(p, zf, "trajectories", size, None)
    except zipfile.BadZipFile as exc:
        raise ArtifactError(f"{p}: not a set artifact (an .npz zip archive): {exc}") from None
    except (OSError, EOFError, ValueError, RecursionError, MemoryError, zlib.error) as exc:
        if isinstance(exc, ArtifactError):
            raise
        raise ArtifactError(f"{p}: not a readable set artifact: {exc}") from None
    except NotImplementedError as exc:  # a zip compression numpy's zipfile cannot read
        raise ArtifactError(f"{p}: not a readable set artifact: {exc}") from None
    try:
        traj = validate_trajectories(traj, f"{p}: trajectories")
    except ValueError as exc:
        raise ArtifactError(str(exc)) from None
    if trajectories_sha256(traj) != meta.get("sha256"):
        raise ArtifactError(f"{p}: sha256 of 'trajectories' does not match its metadata")
    return TrajectorySet(name=p.stem, trajectories=traj, metadata=meta)


def _require_regular_file(p: Path, kind: str) -> None:
    """Refuse a path that is not a regular file (a FIFO would block) or beyond the budget."""
    try:
        st = os.stat(p)
    except OSError as exc:
        raise ArtifactError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ArtifactError(f"{p}: not a regular file")
    problem = over_budget(kind, st.st_size, "the file holds")
    if problem is not None:
        raise ArtifactError(f"{p}: {problem}")


def _read_member(
    p: Path,
    zf: zipfile.ZipFile,
    name: str,
    size: int | None,
    max_chars: int | None,
) -> Any:
    """One array of an npz, its npy header checked before the data is read.

    Args:
        p: the file (for messages).
        zf: the open archive.
        name: the array name (member ``name.npy``).
        size: read ``trajectories``: (K, 60, 2) float32 with K this size (any K up to
            :data:`MAX_SET_SIZE` when None); else (``max_chars`` given) a 0-d unicode string of
            at most ``max_chars`` characters.
        max_chars: see ``size``.
    """
    member = f"{name}.npy"
    if member not in zf.namelist():
        raise ArtifactError(f"{p}: no '{name}' array")
    with zf.open(member) as fh:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            header = np.lib.format.read_array_header_1_0(fh)
        elif version == (2, 0):
            header = np.lib.format.read_array_header_2_0(fh)
        else:
            raise ArtifactError(f"{p}: {name}: npy format version {version} not supported")
    found_shape, fortran, dtype = header
    found = tuple(found_shape)
    if max_chars is not None:
        if dtype.kind != "U" or found != ():
            raise ArtifactError(f"{p}: {name}: a JSON string expected, got {dtype} {found}")
        if dtype.itemsize // 4 > max_chars:
            raise ArtifactError(f"{p}: {name}: longer than {max_chars} characters")
    else:
        k = found[0] if len(found) == 3 and size is None else size
        want = (k, NUM_FUTURE_STEPS, 2)
        if dtype != np.dtype("<f4") or found != want or fortran:
            raise ArtifactError(
                f"{p}: {name}: declared {dtype} {found}, expected float32 (K, "
                f"{NUM_FUTURE_STEPS}, 2) with K = metadata.size ({size})"
            )
        if not 1 <= int(found[0]) <= MAX_SET_SIZE:
            raise ArtifactError(f"{p}: {name}: {found[0]} anchors, the limit is {MAX_SET_SIZE}")
    with zf.open(member) as fh:
        return np.lib.format.read_array(fh, allow_pickle=False)


def write_manifest(
    root: Path | str,
    sets: Mapping[str, TrajectorySet],
    serve: Mapping[str, str],
    info: Mapping[str, Any] | None = None,
    clusters: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``manifest.json`` atomically for sets already saved under ``root``.

    Args:
        root: the output folder.
        sets: set name -> set (as returned by :func:`save_set`).
        serve: serve key -> set name, for each of ``intersection``, ``non_intersection``,
            ``unknown`` and each speed cluster of ``clusters``' scheme.
        info: extra fields (dataset description, scene counts, parameters).
        clusters: the scheme's record (``ClusterScheme.to_dict``) with ``served_by``; None
            writes a two-cluster manifest without one.

    Returns:
        The manifest path.

    Raises:
        ValueError: a scene type without a set, or a served name that is not in ``sets``.
    """
    keys = ClusterScheme.from_dict(dict(clusters) if clusters else None).serve_keys
    missing = [t for t in keys if t not in serve]
    if missing:
        raise ArtifactError(f"serve: no set named for serve keys {missing}")
    unknown = sorted(set(serve.values()) - set(sets))
    if unknown:
        raise ArtifactError(f"serve: sets {unknown} are not in 'sets'")
    doc = {
        "format_version": FORMAT_VERSION,
        "sets": {
            name: {
                "file": f"{name}{SET_SUFFIX}",
                "cluster": s.metadata.get("cluster"),
                "sampler": s.metadata.get("sampler"),
                "size": s.size,
                "requested_size": s.metadata.get("requested_size", s.size),
                "sha256": s.metadata["sha256"],
            }
            for name, s in sorted(sets.items())
        },
        "serve": dict(sorted(serve.items())),
        "info": dict(info or {}),
        **({"clusters": dict(clusters)} if clusters else {}),
    }
    path = Path(root) / MANIFEST_NAME
    write_json_atomic(path, doc)
    return path


def load_manifest(path: Path | str) -> Manifest:
    """Read and check a manifest (a folder or the ``manifest.json`` path).

    Args:
        path: the output folder or its manifest file.

    Returns:
        The manifest (set files are loaded by :meth:`Manifest.load_served`).

    Raises:
        ArtifactError: for any malformed input, naming the file and the field: not a regular
            file, too large, not JSON, wrong version, a set entry without a plain ``file``
            name inside the folder or a ``sha256``, dangling served names.
    """
    p = Path(path)
    if p.is_dir():
        p = p / MANIFEST_NAME
    _require_regular_file(p, "manifest")
    try:
        doc = json.loads(p.read_bytes())
    except (OSError, ValueError, RecursionError, MemoryError) as exc:
        raise ArtifactError(f"{p}: not a readable manifest: {exc}") from None
    _check_document(p, doc, "a manifest must be")
    sets, serve, info = doc.get("sets"), doc.get("serve"), doc.get("info", {})
    if not isinstance(sets, dict) or not isinstance(serve, dict):
        raise ArtifactError(f"{p}: 'sets' and 'serve' must be objects")
    if not isinstance(info, dict):
        raise ArtifactError(f"{p}: 'info' must be an object")
    clusters = doc.get("clusters", {})
    try:
        scheme = ClusterScheme.from_dict(clusters or None)
    except ClusterSchemeError as exc:
        raise ArtifactError(f"{p}: {exc}") from None
    for key in (*scheme.serve_keys, *(k for k in serve if k not in scheme.serve_keys)):
        name = serve.get(key)
        if name is None:
            raise ArtifactError(f"{p}: serve.{key}: no set named")
        if not isinstance(name, str) or name not in sets:
            raise ArtifactError(f"{p}: serve.{key}: set {name!r} is not listed in 'sets'")
    for name, entry in sets.items():
        _check_entry(p, name, entry)
    return Manifest(root=p.parent, sets=sets, serve=serve, info=dict(info), clusters=clusters)


def _check_entry(p: Path, name: str, entry: object) -> None:
    """A set entry: an object with a plain ``file`` name (inside the folder) and a sha256."""
    where = f"{p}: sets.{name}"
    if not isinstance(entry, dict):
        raise ArtifactError(f"{where}: must be an object")
    file = entry.get("file")
    if not isinstance(file, str) or not plain_file_name(file):
        raise ArtifactError(
            f"{where}.file: {file!r} must be a plain file name inside the manifest's folder"
        )
    digest = entry.get("sha256")
    if not isinstance(digest, str) or len(digest) != 64:
        raise ArtifactError(f"{where}.sha256: a sha256 hex digest needed, got {digest!r}")
    size = entry.get("size")
    if size is not None and (isinstance(size, bool) or not isinstance(size, int) or size < 1):
        raise ArtifactError(f"{where}.size: a positive integer needed, got {size!r}")


def plain_file_name(name: object) -> bool:
    """Whether ``name`` is a file name that stays inside its folder (no path, not absolute)."""
    return (
        isinstance(name, str)
        and name not in ("", ".", "..")
        and "/" not in name
        and "\\" not in name
        and "\0" not in name
        and Path(name).name == name
    )


def _check_document(path: Path, doc: object, what: str) -> None:
    """A JSON object of this reader's :data:`FORMAT_VERSION`, or an error naming ``path``."""
    if not isinstance(doc, dict):
        raise ArtifactError(f"{path}: {what} a JSON object")
    if doc.get("format_version") != FORMAT_VERSION:
        found = doc.get("format_version")
        raise ArtifactError(f"{path}: format_version {found!r}, this reader needs {FORMAT_VERSION}")
