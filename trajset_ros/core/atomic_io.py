"""Atomic file writes: a temp file in the destination folder, fsync, then one rename.

A reader never sees a half-written file, and a killed writer leaves only a hidden
``.<name>.*.tmp`` beside the destination. The file gets the mode a plain create would give
(0666 less the umask), not the temp file's 0600, so a node running as another user can read
the artifacts. Every file the package writes goes through here.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np


def temp_file(folder: Path, name: str, tag: str = "") -> tuple[IO[bytes], Path]:
    """A new hidden temporary file ``.<name>.<tag><random>.tmp`` in ``folder``, open to write.

    The one way the package makes the temporary file of an atomic write; it becomes visible
    only through :func:`move_into_place`.

    Args:
        folder: the destination's folder (the rename must not cross file systems).
        name: the destination's file name.
        tag: more of the name before the random part (e.g. ``"<pid>."``).

    Returns:
        The open binary file (mode 0600) and its path.
    """
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.{tag}", suffix=".tmp", dir=folder)
    return os.fdopen(fd, "wb"), Path(tmp)


def sync(fh: IO[bytes], fsync: bool = True) -> None:
    """Flush ``fh`` to the OS, and with ``fsync`` to the disk (durable against power loss)."""
    fh.flush()
    if fsync:
        os.fsync(fh.fileno())


def move_into_place(tmp: Path, path: Path, is_dir: bool = False) -> None:
    """Give a finished temporary file (or folder) its plain-create mode; rename it to ``path``."""
    publish_mode(tmp, is_dir=is_dir)
    os.replace(tmp, path)


def rename(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst`` in one step (replacing a file there), the mode unchanged."""
    os.replace(src, dst)


def replace_dir(src: Path, dst: Path) -> None:
    """Move folder ``src`` to ``dst``, replacing an existing folder there (its files removed)."""
    if not dst.exists():
        os.replace(src, dst)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{dst.name}.", suffix=".old", dir=dst.parent))
    old.rmdir()
    os.replace(dst, old)
    os.replace(src, dst)
    for p in old.iterdir():
        p.unlink()
    old.rmdir()


def atomic_write_bytes(path: Path, data: bytes, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` atomically: temp file in the same folder, fsync, rename.

    Args:
        path: destination (its folder is created).
        data: the bytes.
        fsync: flush to disk before the rename (durable against power loss); without it the
            write is still atomic against a killed process (bulk data that can be remade).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fh, tmp = temp_file(path.parent, path.name)
    try:
        with fh:
            fh.write(data)
            sync(fh, fsync)
        move_into_place(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def atomic_output(path: Path, fsync: bool = True) -> Iterator[Path]:
    """A temp path beside ``path`` for a writer that needs a file name (parquet, av2's own).

    On a clean exit the temp file is fsynced (with ``fsync``), given the plain-create mode and
    renamed onto ``path``; on any error it is removed and ``path`` is left as it was.

    Args:
        path: destination (its folder is created).
        fsync: as in :func:`atomic_write_bytes`.

    Yields:
        The temp path to write (it exists, empty; writers overwrite it).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        if fsync:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        publish_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def current_umask() -> int:
    """The process umask, read without changing it (Linux ``/proc``; else the usual 022)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o022


def publish_mode(path: Path, is_dir: bool = False) -> None:
    """Give a temporary file (0600) or folder (0700) the mode a plain create would give."""
    os.chmod(path, (0o777 if is_dir else 0o666) & ~current_umask())


def write_json_atomic(path: Path, doc: Any) -> None:
    """Write ``doc`` as indented, key-sorted JSON (with a final newline), atomically."""
    atomic_write_bytes(path, (json.dumps(doc, indent=2, sort_keys=True) + "\n").encode())


def save_npy_atomic(path: Path, array: Any) -> None:
    """Write one array as ``.npy`` (no pickle), atomically."""
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(array), allow_pickle=False)
    atomic_write_bytes(path, buf.getvalue())


def save_npz_atomic(path: Path, **arrays: Any) -> None:
    """Write named arrays as an uncompressed ``.npz``, atomically."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())
