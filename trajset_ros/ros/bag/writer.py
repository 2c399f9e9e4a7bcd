"""Write one rosbag2-layout MCAP file (or a rosbag2 bag folder), atomically (SPEC section 7).

Layout written, as rosbag2 Jazzy's ``rosbag2_storage_mcap`` writes it:

- header profile ``ros2``; one schema per type, encoding ``ros2msg``, data the complete
  message definition (:mod:`trajset_ros.ros.bag.msg_defs`);
- one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` and
  ``topic_type_hash`` (RIHS01) (:mod:`trajset_ros.ros.bag.metadata`);
- messages with log time = publish time in nanoseconds and a per-channel sequence number;
- a ``rosbag2`` metadata record (key ``serialized_metadata``: the bag's metadata YAML), chunked
  data with CRCs, message/chunk indexes, a statistics record and summary offsets.

Every file is written to a temporary name in the destination folder and renamed into place
only when complete, so a failed run never leaves a half-written bag. The temporary name carries
the writer's process id (``.<name>.<pid>.<random>.tmp``): a later writer of the same file
removes the empty ones a killed process left and keeps the others under a visible name
(:func:`clear_stale_temp_files`). A finished file whose final rename fails is kept, never
deleted (:attr:`BagWriter.kept`). An OS error names the file. No rclpy here: messages go in as
CDR bytes.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import io
import os
import re
import stat
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Final

from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from trajset_ros.core.atomic_io import publish_mode
from trajset_ros.ros.bag.errors import BagError
from trajset_ros.ros.bag.flushing import FlushingMcapWriter
from trajset_ros.ros.bag.metadata import (
    LIBRARY,
    METADATA_KEY,
    METADATA_NAME,
    PROFILE,
    TopicSpec,
    bagfile_information,
    dump_qos_profiles,
    metadata_yaml,
    serialized_metadata,
)
from trajset_ros.ros.bag.msg_defs import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    normalize_type_name,
    project_definition,
    type_hash,
)

COMPRESSIONS: Final[dict[str, CompressionType]] = {
    "none": CompressionType.NONE,
    "lz4": CompressionType.LZ4,
    "zstd": CompressionType.ZSTD,
}


_STALE_RE: Final[re.Pattern[str]] = re.compile(r"\.(?P<name>.+)\.(?P<pid>\d+)\.[^.]+\.tmp$")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def clear_stale_temp_files(folder: Path, file_name: str) -> list[Path]:
    """Tidy the temporary files that killed writers of ``folder/file_name`` left behind.

    Only this module's own names (``.<file_name>.<pid>.<random>.tmp``) whose process is gone are
    touched: one that holds no message (empty, or a recording killed before its first flush of
    a message) is removed; one with messages (a recording cut short: a valid MCAP up to its
    last flush) is renamed to the visible ``<stem>.interrupted-<pid><suffix>`` and kept.

    Returns:
        The kept (renamed) files.
    """
    kept: list[Path] = []
    try:
        candidates = list(folder.glob(f".{glob.escape(file_name)}.*.tmp"))
    except OSError:
        return kept
    for tmp in candidates:
        m = _STALE_RE.match(tmp.name)
        if m is None or m["name"] != file_name or _pid_alive(int(m["pid"])) or not tmp.is_file():
            continue
        with contextlib.suppress(OSError):
            if not _holds_messages(tmp):
                tmp.unlink()
                continue
            name = Path(file_name)
            dest = folder / f"{name.stem}.interrupted-{m['pid']}{name.suffix}"
            if not dest.exists():
                os.replace(tmp, dest)
                kept.append(dest)
    return kept


def refuse_non_regular(path: Path) -> None:
    """Raise unless ``path`` is absent or a regular file (or a link to one).

    A writer replaces nothing else (a device such as ``/dev/full``, a FIFO, a socket),
    ``--overwrite`` or not.

    Raises:
        OSError: ``EEXIST`` naming the path and what it is.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return
    except OSError:
        return  # a dangling link or no permission: the rename itself will say
    if stat.S_ISREG(st.st_mode):
        return
    kind = (
        "a folder"
        if stat.S_ISDIR(st.st_mode)
        else "a FIFO"
        if stat.S_ISFIFO(st.st_mode)
        else "a device"
        if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
        else "not a regular file"
    )
    raise OSError(errno.EEXIST, f"is {kind}; only a regular file is ever replaced", str(path))


def _holds_messages(path: Path) -> bool:
    """Whether an MCAP file (or what is left of one) holds a chunk or a message record.

    An unreadable or damaged file counts as holding messages (it is kept, never removed).
    """
    try:
        if path.stat().st_size == 0:
            return False
        with path.open("rb") as fh:
            for record in StreamReader(fh, emit_chunks=True).records:
                if isinstance(record, (Chunk, Message)):
                    return True
    except Exception:  # a truncated or foreign file: keep it
        return True
    return False


def _named(exc: OSError, path: Path) -> OSError:
    """The same OS error, naming ``path`` when it named no file (EFBIG, ENOSPC, EIO)."""
    if exc.filename is not None:
        return exc
    return OSError(exc.errno, exc.strerror or str(exc), str(path))


@dataclass
class _TopicState:
    spec: TopicSpec
    channel_id: int
    count: int = 0
    sequence: int = 0


class BagWriter:
    """Write one rosbag2-layout MCAP file (optionally in a rosbag2 bag folder).

    Use as a context manager: on a clean exit the file is finished and renamed into place; on an
    exception the temporary file is removed and nothing appears at the destination.

    Args:
        path: destination ``.mcap`` file. With ``bag_dir=True`` the destination is a folder
            (``path`` with no ``.mcap`` suffix) holding ``<name>_0.mcap`` and ``metadata.yaml``.
        compression: ``none``, ``lz4`` or ``zstd`` (chunk compression).
        chunk_size: chunk size in bytes.
        custom_data: string pairs for the metadata's ``custom_data``.
        bag_dir: write a rosbag2 bag folder instead of a lone file.
        in_memory: build the file in memory and write it once at close (small bags, fast).
        fsync: flush the file to disk before the rename (durable against power loss; the
            rename alone already guarantees that no half-written file appears after a crash).

        keep_finished: when the final rename of a finished file fails, keep the file under a
            visible name (:attr:`kept`) instead of removing it (a recording cannot be redone).
        flush_interval_s: write the file as it goes (:mod:`trajset_ros.ros.bag.flushing`): a
            valid MCAP after every flush, at most this many seconds apart when
            :meth:`flush_if_due` is called often (the recorder); None: the mcap library's
            writer (a file complete only at close). A lone file only.

    Raises:
        BagError: an unknown compression, or ``path`` is an existing folder (a lone file).
        OSError: the temporary file cannot be created (the error names the folder).
    """

    def __init__(
        self,
        path: Path | str,
        compression: str = "zstd",
        chunk_size: int = 1024 * 1024,
        custom_data: Mapping[str, str] | None = None,
        bag_dir: bool = False,
        in_memory: bool = False,
        fsync: bool = True,
        keep_finished: bool = False,
        flush_interval_s: float | None = None,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"{path}: unknown compression {compression!r} (none, lz4, zstd)")
        self.path = Path(path)
        if not bag_dir and self.path.is_dir():
            raise BagError(f"{self.path}: is a folder; give the .mcap file to write")
        self.bag_dir = bag_dir
        self.fsync = fsync
        self.keep_finished = keep_finished
        self.kept: Path | None = None
        """Where a finished file was kept because its final rename failed (else None)."""
        self.stale_kept: list[Path] = []
        """Interrupted recordings of earlier, killed writers, renamed to visible names."""
        self.custom_data = dict(custom_data or {})
        self._topics: dict[str, _TopicState] = {}
        self._schemas: dict[str, int] = {}
        self._start: int | None = None
        self._end: int | None = None
        self._closed = False
        self._tmp_dir: Path | None = None
        if bag_dir:
            self.path = self.path.with_suffix("") if self.path.suffix == ".mcap" else self.path
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._tmp_dir = Path(
                tempfile.mkdtemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
            )
            self.file_name = f"{self.path.name}_0.mcap"
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.file_name = self.path.name
            self.stale_kept = clear_stale_temp_files(self.path.parent, self.file_name)
        self._buffer: io.BytesIO | None = None
        self._fh: IO[bytes]
        self._tmp_file: Path | None = None
        if in_memory:
            self._buffer = io.BytesIO()
            self._fh = self._buffer
        else:
            self._fh = self._open_temp_file()
        self.flush_interval_s = flush_interval_s
        self._writer: Writer | FlushingMcapWriter
        if flush_interval_s is not None and not in_memory and not bag_dir:
            self._writer = FlushingMcapWriter(
                self._fh.fileno(), chunk_size=chunk_size, compression=COMPRESSIONS[compression]
            )
        else:
            self._writer = Writer(
                self._fh,
                chunk_size=chunk_size,
                compression=COMPRESSIONS[compression],
                enable_crcs=True,
            )
        try:
            self._writer.start(profile=PROFILE, library=LIBRARY)
        except OSError as exc:
            self.abort()
            raise _named(exc, self.path) from None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def add_topic(self, spec: TopicSpec, definition: str | None = None) -> int:
        """Register a topic (and its type's schema once); returns its channel id.

        Args:
            spec: the topic.
            definition: the ``ros2msg`` text (default: ``msg_defs/`` or the installed one).
        """
        if spec.name in self._topics:
            return self._topics[spec.name].channel_id
        type_name = normalize_type_name(spec.type)
        if type_name not in self._schemas:
            text = definition if definition is not None else project_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(
                type_name, SCHEMA_ENCODING, text.encode("utf-8")
            )
        channel_id = self._writer.register_channel(
            spec.name,
            MESSAGE_ENCODING,
            self._schemas[type_name],
            {
                "offered_qos_profiles": dump_qos_profiles(spec.qos),
                "topic_type_hash": type_hash(type_name),
            },
        )
        self._topics[spec.name] = _TopicState(TopicSpec(spec.name, type_name, spec.qos), channel_id)
        return channel_id

    def write(
        self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None
    ) -> None:
        """Append one CDR message to a registered topic.

        Raises:
            OSError: the file cannot grow (a full disk, a file-size limit); names the file.
        """
        state = self._topics[topic]
        state.sequence += 1
        state.count += 1
        try:
            self._writer.add_message(
                state.channel_id,
                log_time=log_time_ns,
                data=data,
                publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                sequence=state.sequence,
            )
        except OSError as exc:
            raise _named(exc, self.path) from None
        if self._start is None or log_time_ns < self._start:
            self._start = log_time_ns
        if self._end is None or log_time_ns > self._end:
            self._end = log_time_ns

    def flush_if_due(self) -> bool:
        """Write what is pending when the flush interval has passed (a flushing writer only).

        Returns:
            Whether a flush was made.

        Raises:
            OSError: the file cannot grow (names the file).
        """
        w = self._writer
        if not isinstance(w, FlushingMcapWriter) or self._closed or self.flush_interval_s is None:
            return False
        if time.monotonic() - w.last_flush < self.flush_interval_s:
            return False
        try:
            w.flush()
        except OSError as exc:
            raise _named(exc, self.path) from None
        return True

    def close(self) -> Path:
        """Finish the file and move it into place; returns the destination.

        Raises:
            OSError: writing or the rename failed (names the file). A finished file whose
                rename failed is kept at :attr:`kept` when ``keep_finished``, else removed.
        """
        if self._closed:
            return self.path
        start = self._start or 0
        info = bagfile_information(
            [(s.spec, s.count) for s in self._topics.values()],
            start_ns=start,
            duration_ns=(self._end - start) if self._end is not None else 0,
            file_name=self.file_name,
            custom_data=self.custom_data,
        )
        self._closed = True
        try:
            self._writer.add_metadata(METADATA_NAME, {METADATA_KEY: serialized_metadata(info)})
            self._writer.finish()
        except OSError as exc:
            self.abort()
            raise _named(exc, self.path) from None
        finished = False
        try:
            if self._buffer is not None:
                with self._open_temp_file() as fh:
                    fh.write(self._buffer.getvalue())
                    self._sync(fh)
            else:
                self._sync(self._fh)
                self._fh.close()
            assert self._tmp_file is not None
            publish_mode(self._tmp_file)
            finished = True
            if self._tmp_dir is None:
                refuse_non_regular(self.path)
                os.replace(self._tmp_file, self.path)
            else:
                os.replace(self._tmp_file, self._tmp_dir / self.file_name)
                (self._tmp_dir / "metadata.yaml").write_text(metadata_yaml(info), encoding="utf-8")
                publish_mode(self._tmp_dir, is_dir=True)
                _replace_dir(self._tmp_dir, self.path)
        except BaseException as exc:
            if finished and self.keep_finished and self._tmp_dir is None:
                self.kept = self._keep_finished()
            else:
                self._cleanup()
            if isinstance(exc, OSError):
                if self.kept is not None:
                    raise OSError(
                        exc.errno or errno.EIO,
                        f"{exc.strerror or exc}; the finished recording is kept as {self.kept}",
                        str(self.path),
                    ) from None
                raise _named(exc, self.path) from None
            raise
        return self.path

    def _keep_finished(self) -> Path:
        """Move the finished temporary file to a visible name beside it (or leave it)."""
        assert self._tmp_file is not None
        name = Path(self.file_name)
        dest = self._tmp_file.with_name(f"{name.stem}.unsaved-{os.getpid()}{name.suffix}")
        try:
            if dest.exists():
                return self._tmp_file
            os.replace(self._tmp_file, dest)
        except OSError:
            return self._tmp_file
        return dest

    def keep_partial(self) -> Path | None:
        """Stop writing; keep the file so far as ``<stem>.interrupted-<pid>.mcap``.

        A flushing writer's file is a valid MCAP up to its last flush; it is kept beside the
        destination.

        Returns:
            The kept file, or None (not a flushing writer, or nothing could be kept: then the
            temporary file is removed as by :meth:`abort`).
        """
        if not isinstance(self._writer, FlushingMcapWriter) or self._tmp_file is None:
            self.abort()
            return None
        self._closed = True
        with contextlib.suppress(OSError):
            self._fh.close()
        name = Path(self.file_name)
        dest = self.path.parent / f"{name.stem}.interrupted-{os.getpid()}{name.suffix}"
        try:
            publish_mode(self._tmp_file)
            os.replace(self._tmp_file, dest)
        except OSError:
            return self._tmp_file
        self.kept = dest
        return dest

    def abort(self) -> None:
        """Drop everything written; nothing appears at the destination (a kept file stays)."""
        if self.kept is not None:
            return
        self._closed = True
        if self._buffer is None:
            with contextlib.suppress(OSError):
                self._fh.close()
        self._cleanup()

    def _open_temp_file(self) -> IO[bytes]:
        """Create the hidden temporary file beside the destination (or in the temp folder)."""
        folder = self._tmp_dir if self._tmp_dir is not None else self.path.parent
        prefix = f".{self.file_name}.{os.getpid()}."
        try:
            fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=folder)
        except OSError as exc:
            raise _named(exc, folder) from None
        self._tmp_file = Path(tmp)
        return os.fdopen(fd, "wb")

    def _sync(self, fh: IO[bytes]) -> None:
        fh.flush()
        if self.fsync:
            os.fsync(fh.fileno())

    def _cleanup(self) -> None:
        if self._tmp_file is not None:
            self._tmp_file.unlink(missing_ok=True)
        if self._tmp_dir is not None and self._tmp_dir.exists():
            for p in self._tmp_dir.iterdir():
                p.unlink(missing_ok=True)
            self._tmp_dir.rmdir()


def _replace_dir(src: Path, dst: Path) -> None:
    """Move folder ``src`` to ``dst``, replacing an existing bag folder there."""
    if dst.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{dst.name}.", suffix=".old", dir=dst.parent))
        old.rmdir()
        os.replace(dst, old)
        os.replace(src, dst)
        for p in old.iterdir():
            p.unlink()
        old.rmdir()
    else:
        os.replace(src, dst)
