"""The output folder of a build: its lock, the record of the files a build wrote, temp files.

A build never removes or replaces a file it did not write. What it wrote is recorded in
``SETS_DIR/.trajset_written.json`` (:data:`LEDGER_NAME`) *before* each file is written, so a
killed build still knows its files; the files listed by the folder's own build manifest count
as written too (a folder made before the record existed). Anything else in the folder is
foreign: it is left alone, and an unreadable foreign ``.npz`` is reported, never replaced.

One build at a time writes to a folder: :class:`OutputLock` holds ``fcntl.flock`` on
``SETS_DIR/.trajset_build.lock`` for the whole run, and a second build is refused with an
error naming the folder. Under the lock, the temp files a killed build left (the hidden
``.<name>.*.tmp`` of ``core.atomic_io``) of the files it writes are removed.
"""

from __future__ import annotations

import fcntl
import glob
import json
import os
import zipfile
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any, Final

import numpy as np

from trajset_ros.build.cache import read_json
from trajset_ros.build.config import BuildError
from trajset_ros.build.progress import log
from trajset_ros.core.atomic_io import publish_mode, write_json_atomic
from trajset_ros.sets.artifacts import FORMAT_VERSION, MANIFEST_NAME, SET_SUFFIX, plain_file_name
from trajset_ros.sets.provenance import SCENES_FILE

LOCK_NAME: Final[str] = ".trajset_build.lock"
LEDGER_NAME: Final[str] = ".trajset_written.json"
LEDGER_VERSION: Final[int] = 1
# Files every build writes besides its sets (the manifest is replaced only by a new one).
FIXED_FILES: Final[tuple[str, ...]] = (MANIFEST_NAME, SCENES_FILE, LEDGER_NAME)
UNREADABLE: Final[object] = object()


class OutputBusyError(BuildError):
    """Another build holds the output folder's lock (a runtime condition: exit 1)."""


class OutputLock:
    """An exclusive, non-blocking ``flock`` on the folder's lock file (held while open).

    Args:
        out: the output folder (created).

    Raises:
        OutputBusyError: another build holds the lock.
    """

    def __init__(self, out: Path) -> None:
        self.path = out / LOCK_NAME
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        created = not self.path.exists()
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        if created:
            publish_mode(self.path)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputBusyError(
                f"{self.path.parent}: another trajset build is writing to this folder "
                f"(it holds {self.path.name}); wait for it to finish or choose another --out"
            ) from None
        self._fd = fd
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        # The lock file stays: removing it would let a third build lock a new inode.
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def set_format_version(path: Path) -> Any:
    """The ``format_version`` in a set file's metadata (None if absent), or :data:`UNREADABLE`."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            meta = json.loads(str(npz["metadata"]))
    except (OSError, ValueError, KeyError, EOFError, RecursionError, zipfile.BadZipFile):
        return UNREADABLE
    except AttributeError:  # an .npy, not an .npz
        return UNREADABLE
    return meta.get("format_version") if isinstance(meta, dict) else None


class WrittenFiles:
    """The record of the files builds wrote to one output folder (:data:`LEDGER_NAME`).

    Args:
        out: the output folder.
    """

    def __init__(self, out: Path) -> None:
        self.out = out
        self.path = out / LEDGER_NAME
        doc = read_json(self.path, cached=False)
        files = doc.get("files") if isinstance(doc, dict) else None
        self._files: set[str] = {f for f in files or () if plain_file_name(f)}
        self._files |= _manifest_files(out)

    @property
    def files(self) -> frozenset[str]:
        """Names of the files builds wrote here (set files, the scene list)."""
        return frozenset(self._files)

    def owns(self, name: str) -> bool:
        """Whether a build wrote ``name``."""
        return name in self._files or name in FIXED_FILES

    def record(self, names: Iterable[str]) -> None:
        """Record names about to be written (before writing them)."""
        new = set(names) - self._files
        if new:
            self._files |= new
            self._save()

    def keep_only(self, names: Iterable[str]) -> list[str]:
        """Remove the files builds wrote that ``names`` no longer lists; return their names."""
        keep = set(names)
        removed = sorted(self._files - keep)
        for name in removed:
            (self.out / name).unlink(missing_ok=True)
        self._files = keep
        self._save()
        return removed

    def _save(self) -> None:
        write_json_atomic(self.path, {"version": LEDGER_VERSION, "files": sorted(self._files)})


def _manifest_files(out: Path) -> set[str]:
    """Set files listed by the folder's manifest, when a build wrote it (``info.build``)."""
    doc = read_json(out / MANIFEST_NAME, cached=False)
    if not isinstance(doc, dict) or not isinstance(doc.get("sets"), dict):
        return set()
    info = doc.get("info")
    if not isinstance(info, dict) or not isinstance(info.get("build"), dict):
        return set()
    names = [e.get("file") for e in doc["sets"].values() if isinstance(e, dict)]
    return {str(n) for n in names if plain_file_name(n) and str(n).endswith(SET_SUFFIX)}


def remove_stale_temp_files(out: Path, names: Iterable[str], cache: Path) -> int:
    """Remove the ``.<name>.*.tmp`` temp files of ``names`` in ``out`` and all in the cache.

    Call under the :class:`OutputLock` (no other build of the folder is writing).

    Returns:
        How many were removed.
    """
    removed = 0
    for name in sorted(set(names)):
        for p in out.glob(f".{glob.escape(name)}.*.tmp"):
            if p.is_file():
                p.unlink(missing_ok=True)
                removed += 1
    if cache.is_dir():
        for p in cache.rglob(".*.tmp"):
            if p.is_file():
                p.unlink(missing_ok=True)
                removed += 1
    if removed:
        log(f"{out}: removed {removed} temp file(s) left by a killed build")
    return removed


def check_output_folder(
    out: Path, written: WrittenFiles, to_write: Iterable[str], force: bool
) -> None:
    """Refuse a folder this build cannot write safely.

    Refused (:class:`BuildError`): a manifest of another format version or unreadable (unless
    ``force``: then the new manifest replaces it at the end), a foreign set file of another
    format version (unless ``force``; it is then left alone), and any foreign file at the name
    of a file this build writes, unless ``force`` and it is a set artifact. Foreign unreadable
    ``.npz`` files are reported and left alone.

    Args:
        out: the output folder.
        written: the folder's record of written files.
        to_write: names of the set files this build writes.
        force: replace artifacts of another format version.
    """
    if not out.exists():
        return
    if not out.is_dir():
        raise BuildError(f"{out}: exists and is not a folder")
    problems: list[str] = []
    manifest = out / MANIFEST_NAME
    if manifest.exists():
        doc = read_json(manifest, cached=False)
        version = doc.get("format_version") if isinstance(doc, dict) else UNREADABLE
        if version is UNREADABLE:
            problems.append(f"{MANIFEST_NAME}: not a readable manifest")
        elif version != FORMAT_VERSION:
            problems.append(f"{MANIFEST_NAME}: format_version {version!r}")
    targets = set(to_write)
    for p in sorted(out.glob(f"*{SET_SUFFIX}")):
        if written.owns(p.name):
            continue
        version = set_format_version(p)
        if p.name in targets and (version is UNREADABLE or not force):
            raise BuildError(
                f"{p}: this build would replace a file it did not write; move it away "
                "or choose another --out"
            )
        if version is UNREADABLE:
            log(f"{p.name}: not a set artifact written by a build; left alone")
        elif version != FORMAT_VERSION:
            problems.append(f"{p.name}: format_version {version!r}")
    if problems and not force:
        more = "" if len(problems) == 1 else f" and {len(problems) - 1} more"
        raise BuildError(
            f"{out}: holds artifacts of another format version ({problems[0]}{more}); "
            "use --force to replace them"
        )
    if problems:
        log(f"--force: {len(problems)} artifact(s) of another format version will be replaced")
