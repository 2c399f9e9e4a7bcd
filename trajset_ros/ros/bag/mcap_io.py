"""rosbag2-compatible MCAP files: writing and validated reading (SPEC section 7).

Layout written, as rosbag2 Jazzy's ``rosbag2_storage_mcap`` writes it:

- header profile ``ros2``; one schema per type, encoding ``ros2msg``, data the complete
  message definition (:mod:`trajset_ros.ros.bag.msg_defs`);
- one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (the YAML
  rosbag2 writes: a sequence of profiles with history, depth, reliability, durability, deadline,
  lifespan, liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions, the
  policies by name as in metadata version 9) and ``topic_type_hash`` (RIHS01);
- messages with log time = publish time in nanoseconds and a per-channel sequence number;
- a ``rosbag2`` metadata record (key ``serialized_metadata``: the bag's metadata YAML), chunked
  data with CRCs, message/chunk indexes, a statistics record and summary offsets.

Every file is written to a temporary name in the destination folder and renamed into place
only when complete, so a failed run never leaves a half-written bag. Reading validates the
file (magic, footer, summary, chunk CRCs, schema encoding, known message types) and raises
:class:`BagError` naming the file and what is wrong.

No rclpy here: messages go in and come out as CDR bytes.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Final

import yaml
from mcap.reader import SeekingReader
from mcap.records import Channel, Schema
from mcap.writer import CompressionType, Writer

from trajset_ros.core.errors import TrajsetError
from trajset_ros.ros.bag.msg_defs import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    normalize_type_name,
    project_definition,
    type_hash,
)

PROFILE: Final[str] = "ros2"
LIBRARY: Final[str] = "trajset_ros/0.1.0 (mcap-python)"
METADATA_NAME: Final[str] = "rosbag2"
METADATA_KEY: Final[str] = "serialized_metadata"
ROSBAG2_VERSION: Final[int] = 9
ROS_DISTRO: Final[str] = "jazzy"
INFINITE_SEC: Final[int] = 9223372036
INFINITE_NSEC: Final[int] = 854775807
COMPRESSIONS: Final[dict[str, CompressionType]] = {
    "none": CompressionType.NONE,
    "lz4": CompressionType.LZ4,
    "zstd": CompressionType.ZSTD,
}


_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


_PLAIN_RE: Final[re.Pattern[str]] = re.compile(r"^[A-Za-z_/][A-Za-z0-9_./-]*$")
_YAML_WORDS: Final[frozenset[str]] = frozenset(
    {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}
)


def _scalar(value: Any) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if _PLAIN_RE.fullmatch(text) and text.lower() not in _YAML_WORDS:
        return text
    return '"' + "".join(_escape(c) for c in text) + '"'


def _escape(c: str) -> str:
    """One character inside a YAML double-quoted scalar."""
    if c in '"\\':
        return "\\" + c
    code = ord(c)
    if code < 0x20 or 0x7F <= code <= 0x9F or c in "\u2028\u2029\ufeff" or not c.isprintable():
        return (
            f"\\x{code:02x}"
            if code <= 0xFF
            else f"\\u{code:04x}"
            if code <= 0xFFFF
            else f"\\U{code:08x}"
        )
    return c


def _inline(value: Any) -> str:
    if isinstance(value, Mapping):
        return "{}"
    if isinstance(value, list):
        return "[]"
    return _scalar(value)


def _emit(value: Any, indent: int, lines: list[str]) -> None:
    pad = " " * indent
    if isinstance(value, Mapping):
        for key, item in value.items():
            if isinstance(item, Mapping) and item:
                lines.append(f"{pad}{_scalar(key)}:")
                _emit(item, indent + 2, lines)
            elif isinstance(item, list) and item:
                lines.append(f"{pad}{_scalar(key)}:")
                _emit(item, indent, lines)
            else:
                lines.append(f"{pad}{_scalar(key)}: {_inline(item)}")
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, (Mapping, list)) and item:
                sub: list[str] = []
                _emit(item, indent + 2, sub)
                sub[0] = f"{pad}- {sub[0][indent + 2 :]}"
                lines.extend(sub)
            else:
                lines.append(f"{pad}- {_inline(item)}")
    else:
        lines.append(f"{pad}{_scalar(value)}")


def _dump_yaml(doc: Any) -> str:
    """Block-style YAML of dicts, lists, str, int, bool and None (as rosbag2's metadata looks).

    Hand-written because PyYAML's representer costs milliseconds per bag; a test checks that
    PyYAML parses it back to the same document.
    """
    lines: list[str] = []
    _emit(doc, 0, lines)
    return "\n".join(lines) + "\n"


def _load_yaml(text: str) -> Any:
    return yaml.load(text, Loader=_Loader)  # a safe loader


class BagError(TrajsetError):
    """A bag that cannot be read or written; the message names the file and the fault."""


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 records it.

    Attributes:
        history: ``keep_last``, ``keep_all``, ``system_default`` or ``unknown``.
        depth: history depth (0 when unknown).
        reliability: ``reliable``, ``best_effort``, ``system_default`` or ``unknown``.
        durability: ``volatile``, ``transient_local``, ``system_default`` or ``unknown``.
        deadline: (sec, nsec); (9223372036, 854775807) is infinite.
        lifespan: (sec, nsec).
        liveliness: ``automatic``, ``manual_by_topic``, ``system_default`` or ``unknown``.
        liveliness_lease_duration: (sec, nsec).
        avoid_ros_namespace_conventions: as in rmw.
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    lifespan: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The profile as the YAML mapping rosbag2 writes (metadata version 9)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": {"sec": self.deadline[0], "nsec": self.deadline[1]},
            "lifespan": {"sec": self.lifespan[0], "nsec": self.lifespan[1]},
            "liveliness": self.liveliness,
            "liveliness_lease_duration": {
                "sec": self.liveliness_lease_duration[0],
                "nsec": self.liveliness_lease_duration[1],
            },
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @property
    def latched(self) -> bool:
        """Transient-local durability (a late subscriber still gets the last message)."""
        return self.durability == "transient_local"


LATCHED_QOS: Final[QosProfile] = QosProfile(depth=1, durability="transient_local")
STREAM_QOS: Final[QosProfile] = QosProfile(depth=10)

# rmw enum values, for profiles written by rosbag2 before metadata version 9 (integers).
_HISTORY: Final[dict[int, str]] = {0: "system_default", 1: "keep_last", 2: "keep_all"}
_RELIABILITY: Final[dict[int, str]] = {0: "system_default", 1: "reliable", 2: "best_effort"}
_DURABILITY: Final[dict[int, str]] = {0: "system_default", 1: "transient_local", 2: "volatile"}
_LIVELINESS: Final[dict[int, str]] = {0: "system_default", 1: "automatic", 3: "manual_by_topic"}


def dump_qos_profiles(profiles: Sequence[QosProfile]) -> str:
    """The ``offered_qos_profiles`` channel metadata text, formatted as yaml-cpp dumps it.

    Args:
        profiles: the offered profiles (one per publisher).

    Returns:
        A YAML block sequence (``""`` for no profiles, as rosbag2 writes an empty vector as
        ``[]``).
    """
    if not profiles:
        return "[]"
    lines: list[str] = []
    for p in profiles:
        d = p.to_dict()
        first = True
        for key, value in d.items():
            lead = "- " if first else "  "
            first = False
            if isinstance(value, dict):
                lines.append(f"{lead}{key}:")
                lines.extend(f"    {k}: {v}" for k, v in value.items())
            elif isinstance(value, bool):
                lines.append(f"{lead}{key}: {'true' if value else 'false'}")
            else:
                lines.append(f"{lead}{key}: {value}")
    return "\n".join(lines)


def _policy(value: Any, table: Mapping[int, str]) -> str:
    if isinstance(value, bool):
        return "unknown"
    if isinstance(value, int):
        return table.get(value, "unknown")
    return str(value).lower()


def _time(value: Any) -> tuple[int, int]:
    if not isinstance(value, Mapping):
        return (0, 0)
    return (int(value.get("sec", 0)), int(value.get("nsec", 0)))


def parse_qos_profiles(
    text: str | Sequence[Any], where: str = "offered_qos_profiles"
) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` (rosbag2 v8 integers or v9 names, string or parsed YAML).

    Raises:
        BagError: the text is not a YAML sequence of mappings.
    """
    if isinstance(text, str):
        if not text.strip():
            return []
        try:
            doc = _load_yaml(text)
        except yaml.YAMLError as exc:
            raise BagError(f"{where}: not YAML ({exc})") from None
    else:
        doc = list(text)
    if doc is None:
        return []
    if not isinstance(doc, list) or not all(isinstance(x, Mapping) for x in doc):
        raise BagError(f"{where}: expected a sequence of QoS mappings, got {type(doc).__name__}")
    out = []
    for item in doc:
        out.append(
            QosProfile(
                history=_policy(item.get("history", "unknown"), _HISTORY),
                depth=int(item.get("depth", 0) or 0),
                reliability=_policy(item.get("reliability", "unknown"), _RELIABILITY),
                durability=_policy(item.get("durability", "unknown"), _DURABILITY),
                deadline=_time(item.get("deadline")),
                lifespan=_time(item.get("lifespan")),
                liveliness=_policy(item.get("liveliness", "unknown"), _LIVELINESS),
                liveliness_lease_duration=_time(item.get("liveliness_lease_duration")),
                avoid_ros_namespace_conventions=bool(
                    item.get("avoid_ros_namespace_conventions", False)
                ),
            )
        )
    return out


@dataclass(frozen=True)
class TopicSpec:
    """A topic to write.

    Attributes:
        name: topic name (``/av2/map``).
        type: ``pkg/msg/Type``.
        qos: offered QoS profiles recorded for it.
    """

    name: str
    type: str
    qos: tuple[QosProfile, ...] = (STREAM_QOS,)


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
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"{path}: unknown compression {compression!r} (none, lz4, zstd)")
        self.path = Path(path)
        self.bag_dir = bag_dir
        self.fsync = fsync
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
        self._buffer: io.BytesIO | None = None
        self._fh: IO[bytes]
        self._tmp_file: Path | None = None
        if in_memory:
            self._buffer = io.BytesIO()
            self._fh = self._buffer
        else:
            folder = self._tmp_dir if self._tmp_dir is not None else self.path.parent
            fd, tmp = tempfile.mkstemp(prefix=f".{self.file_name}.", suffix=".tmp", dir=folder)
            self._tmp_file = Path(tmp)
            self._fh = os.fdopen(fd, "wb")
        self._writer = Writer(
            self._fh,
            chunk_size=chunk_size,
            compression=COMPRESSIONS[compression],
            enable_crcs=True,
        )
        self._writer.start(profile=PROFILE, library=LIBRARY)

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
        """Append one CDR message to a registered topic."""
        state = self._topics[topic]
        state.sequence += 1
        state.count += 1
        self._writer.add_message(
            state.channel_id,
            log_time=log_time_ns,
            data=data,
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            sequence=state.sequence,
        )
        if self._start is None or log_time_ns < self._start:
            self._start = log_time_ns
        if self._end is None or log_time_ns > self._end:
            self._end = log_time_ns

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(s.count for s in self._topics.values())

    def metadata(self) -> dict[str, Any]:
        """The rosbag2 bag metadata (``rosbag2_bagfile_information``) of what was written."""
        start = self._start or 0
        duration = (self._end - start) if self._end is not None else 0
        count = self.message_count
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": s.spec.name,
                        "type": s.spec.type,
                        "serialization_format": MESSAGE_ENCODING,
                        "offered_qos_profiles": [q.to_dict() for q in s.spec.qos],
                        "type_description_hash": type_hash(s.spec.type),
                    },
                    "message_count": s.count,
                }
                for s in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [
                {
                    "path": self.file_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": dict(self.custom_data),
            "ros_distro": ROS_DISTRO,
        }

    def close(self) -> Path:
        """Finish the file and move it into place; returns the destination."""
        if self._closed:
            return self.path
        meta = self.metadata()
        self._writer.add_metadata(METADATA_NAME, {METADATA_KEY: _dump_yaml(meta)})
        self._writer.finish()  # type: ignore[no-untyped-call]
        self._closed = True
        try:
            if self._buffer is not None:
                data = self._buffer.getvalue()
                folder = self._tmp_dir if self._tmp_dir is not None else self.path.parent
                fd, tmp = tempfile.mkstemp(prefix=f".{self.file_name}.", suffix=".tmp", dir=folder)
                self._tmp_file = Path(tmp)
                with os.fdopen(fd, "wb") as fh:
                    fh.write(data)
                    fh.flush()
                    if self.fsync:
                        os.fsync(fh.fileno())
            else:
                self._fh.flush()
                if self.fsync:
                    os.fsync(self._fh.fileno())
                self._fh.close()
            assert self._tmp_file is not None
            _publish_mode(self._tmp_file)
            if self._tmp_dir is None:
                os.replace(self._tmp_file, self.path)
            else:
                os.replace(self._tmp_file, self._tmp_dir / self.file_name)
                doc = {"rosbag2_bagfile_information": meta}
                (self._tmp_dir / "metadata.yaml").write_text(_dump_yaml(doc), encoding="utf-8")
                _publish_mode(self._tmp_dir, is_dir=True)
                _replace_dir(self._tmp_dir, self.path)
        except BaseException:
            self._cleanup()
            raise
        return self.path

    def abort(self) -> None:
        """Drop everything written; nothing appears at the destination."""
        self._closed = True
        if self._buffer is None:
            with contextlib.suppress(OSError):
                self._fh.close()
        self._cleanup()

    def _cleanup(self) -> None:
        if self._tmp_file is not None:
            self._tmp_file.unlink(missing_ok=True)
        if self._tmp_dir is not None and self._tmp_dir.exists():
            for p in self._tmp_dir.iterdir():
                p.unlink(missing_ok=True)
            self._tmp_dir.rmdir()


def _umask() -> int:
    """The process umask, read without changing it (Linux ``/proc``; else the usual 022)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o022


def _publish_mode(path: Path, is_dir: bool = False) -> None:
    """Give a temporary file (0600) or folder (0700) the mode a plain create would give."""
    os.chmod(path, (0o777 if is_dir else 0o666) & ~_umask())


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


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag.

    Attributes:
        name: topic name.
        type: ``pkg/msg/Type`` (the schema name).
        count: number of messages.
        qos: the recorded offered QoS profiles.
        definition: the schema's ``ros2msg`` text.
        type_hash: the channel's ``topic_type_hash`` (``""`` if absent).
    """

    name: str
    type: str
    count: int
    qos: tuple[QosProfile, ...]
    definition: str
    type_hash: str = ""

    @property
    def latched(self) -> bool:
        """Every recorded publisher offered transient-local durability."""
        return bool(self.qos) and all(q.latched for q in self.qos)


@dataclass
class BagContents:
    """A validated bag: topics, time span, and (on demand) its messages.

    Attributes:
        path: the ``.mcap`` file.
        topics: per topic name.
        start_ns: earliest log time.
        end_ns: latest log time.
        message_count: total messages.
        library: the writer's library string.
        metadata: the ``rosbag2`` metadata record parsed (empty if absent).
    """

    path: Path
    topics: dict[str, TopicInfo]
    start_ns: int
    end_ns: int
    message_count: int
    library: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def duration_ns(self) -> int:
        """End minus start log time."""
        return self.end_ns - self.start_ns if self.message_count else 0

    def messages(self, topics: Sequence[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time ns, CDR bytes) in log-time order.

        Raises:
            BagError: the data section is corrupt.
        """
        try:
            with self.path.open("rb") as fh:
                reader = SeekingReader(fh, validate_crcs=True)
                for _, channel, message in reader.iter_messages(
                    topics=list(topics) if topics is not None else None, log_time_order=True
                ):
                    yield channel.topic, message.log_time, message.data
        except BagError:
            raise
        except Exception as exc:  # McapError, zstd, struct, EOF ...
            raise BagError(
                f"{self.path}: corrupt MCAP data ({type(exc).__name__}: {exc})"
            ) from None


def resolve_bag_file(path: Path | str) -> Path:
    """The ``.mcap`` file of a bag: the file itself or the one file of a bag folder.

    Raises:
        BagError: no such file, or a folder without exactly one ``.mcap`` file.
    """
    p = Path(path)
    if p.is_dir():
        files = sorted(p.glob("*.mcap"))
        if len(files) != 1:
            raise BagError(
                f"{p}: a bag folder must hold exactly one .mcap file, found {len(files)}"
            )
        return files[0]
    if not p.is_file():
        raise BagError(f"{p}: no such bag file")
    return p


def open_bag(path: Path | str, verify: bool = True) -> BagContents:
    """Open and validate a rosbag2 MCAP file.

    Checks: MCAP magic, header profile ``ros2``, footer and summary present (a truncated file has
    none), statistics record, every schema ``ros2msg`` with a ``pkg/msg/Type`` name, every channel
    ``cdr`` with parseable ``offered_qos_profiles``; with ``verify`` every chunk is read with its
    CRC checked and the message counts are compared with the statistics.

    Args:
        path: a ``.mcap`` file or a bag folder holding one.
        verify: read every message once.

    Returns:
        The bag's contents.

    Raises:
        BagError: naming the file and the fault.
    """
    file = resolve_bag_file(path)
    try:
        with file.open("rb") as fh:
            head = fh.read(8)
            if head != b"\x89MCAP0\r\n":
                raise BagError(f"{file}: not an MCAP file (bad magic)")
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            if size < 8 + 9 + 37:
                raise BagError(f"{file}: truncated MCAP file ({size} bytes)")
            fh.seek(-8, os.SEEK_END)
            if fh.read(8) != b"\x89MCAP0\r\n":
                raise BagError(f"{file}: truncated or corrupt MCAP file (no end magic)")
            fh.seek(0)
            reader = SeekingReader(fh, validate_crcs=True)
            header = reader.get_header()
            summary = reader.get_summary()
            metadata: dict[str, Any] = {}
            for rec in reader.iter_metadata():
                if rec.name == METADATA_NAME and METADATA_KEY in rec.metadata:
                    doc = _load_yaml(rec.metadata[METADATA_KEY])
                    if isinstance(doc, dict):
                        metadata = doc
    except BagError:
        raise
    except Exception as exc:  # the mcap library raises many kinds on a bad file
        raise BagError(
            f"{file}: truncated or corrupt MCAP file ({type(exc).__name__}: {exc})"
        ) from None
    if header.profile != PROFILE:
        raise BagError(f"{file}: MCAP profile is {header.profile!r}, not {PROFILE!r}")
    if summary is None:
        raise BagError(f"{file}: MCAP file has no summary section (truncated or unfinished)")
    if summary.statistics is None:
        raise BagError(f"{file}: MCAP file has no statistics record")
    topics = _topics_of(
        file, summary.schemas, summary.channels, summary.statistics.channel_message_counts
    )
    stats = summary.statistics
    contents = BagContents(
        path=file,
        topics=topics,
        start_ns=int(stats.message_start_time),
        end_ns=int(stats.message_end_time),
        message_count=int(stats.message_count),
        library=header.library,
        metadata=metadata,
    )
    if verify:
        counts = dict.fromkeys(topics, 0)
        for topic, _, _ in contents.messages():
            counts[topic] = counts.get(topic, 0) + 1
        expected = {name: t.count for name, t in topics.items()}
        if counts != expected:
            raise BagError(f"{file}: message counts {counts} differ from the statistics {expected}")
    return contents


def _topics_of(
    file: Path,
    schemas: Mapping[int, Schema],
    channels: Mapping[int, Channel],
    counts: Mapping[int, int],
) -> dict[str, TopicInfo]:
    topics: dict[str, TopicInfo] = {}
    for cid, ch in sorted(channels.items()):
        schema = schemas.get(ch.schema_id)
        if schema is None:
            raise BagError(f"{file}: topic {ch.topic!r} has no schema (id {ch.schema_id})")
        if schema.encoding != SCHEMA_ENCODING:
            raise BagError(
                f"{file}: topic {ch.topic!r}: unknown schema encoding {schema.encoding!r} "
                f"(expected {SCHEMA_ENCODING!r})"
            )
        try:
            type_name = normalize_type_name(schema.name)
        except ValueError:
            raise BagError(
                f"{file}: topic {ch.topic!r}: unknown schema {schema.name!r} (not pkg/msg/Type)"
            ) from None
        if ch.message_encoding != MESSAGE_ENCODING:
            raise BagError(
                f"{file}: topic {ch.topic!r}: message encoding {ch.message_encoding!r}, "
                f"expected {MESSAGE_ENCODING!r}"
            )
        qos = parse_qos_profiles(
            ch.metadata.get("offered_qos_profiles", ""), f"{file}: topic {ch.topic!r}"
        )
        if ch.topic in topics:
            raise BagError(f"{file}: topic {ch.topic!r} appears on two channels")
        topics[ch.topic] = TopicInfo(
            name=ch.topic,
            type=type_name,
            count=int(counts.get(cid, 0)),
            qos=tuple(qos),
            definition=schema.data.decode("utf-8", errors="replace"),
            type_hash=ch.metadata.get("topic_type_hash", ""),
        )
    return topics
