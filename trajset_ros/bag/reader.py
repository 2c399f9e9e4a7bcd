"""Open and validate a rosbag2 MCAP file; its topics, time span and messages (SPEC section 7).

Reading validates the file (magic, footer, summary, chunk CRCs, schema encoding, known message
types) and raises :class:`~trajset_ros.bag.errors.BagError` naming the file and what is
wrong. Opening refuses a chunk whose declared decompressed length exceeds the budget (from the
chunk indexes, before any chunk is read); messages are read through
:mod:`trajset_ros.bag.chunks`, which checks every chunk and message again before it is
decompressed. No rclpy here: messages come out as CDR bytes.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from mcap.reader import SeekingReader
from mcap.records import Channel, Schema

from trajset_ros.bag.chunks import check_chunk_indexes, iter_messages, record_size_limit
from trajset_ros.bag.errors import BagError
from trajset_ros.bag.metadata import (
    METADATA_KEY,
    METADATA_NAME,
    PROFILE,
    QosProfile,
    parse_qos_profiles,
)
from trajset_ros.bag.msg_defs import MESSAGE_ENCODING, SCHEMA_ENCODING, normalize_type_name
from trajset_ros.bag.yaml_text import load_yaml

MAGIC: Final[bytes] = b"\x89MCAP0\r\n"
_MIN_FILE_SIZE: Final[int] = 8 + 9 + 37  # magic, header record, footer record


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
                reader = SeekingReader(
                    fh, validate_crcs=True, record_size_limit=record_size_limit()
                )
                summary = reader.get_summary()
                selected = set(topics) if topics is not None else None
                for channel, message in iter_messages(fh, self.path, summary, selected):
                    yield channel.topic, message.log_time, message.data
        except BagError:
            raise
        except OSError as exc:
            raise BagError(
                f"{self.path}: cannot read the bag file: {exc.strerror or exc}"
            ) from None
        except Exception as exc:  # McapError, zstd, struct, EOF ...
            raise _corrupt(self.path, "corrupt MCAP data", exc) from None


def _corrupt(file: Path, what: str, exc: Exception) -> BagError:
    """The error for a fault the mcap library (or a decompressor) raised."""
    return BagError(f"{file}: {what} ({type(exc).__name__}: {exc})")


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
            if fh.read(8) != MAGIC:
                raise BagError(f"{file}: not an MCAP file (bad magic)")
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            if size < _MIN_FILE_SIZE:
                raise BagError(f"{file}: truncated MCAP file ({size} bytes)")
            fh.seek(-8, os.SEEK_END)
            if fh.read(8) != MAGIC:
                raise BagError(f"{file}: truncated or corrupt MCAP file (no end magic)")
            fh.seek(0)
            reader = SeekingReader(fh, validate_crcs=True, record_size_limit=record_size_limit())
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None:  # iter_metadata would read (and decompress) the whole file
                raise BagError(
                    f"{file}: MCAP file has no summary section (truncated or unfinished)"
                )
            check_chunk_indexes(file, summary)
            metadata: dict[str, Any] = {}
            for rec in reader.iter_metadata():
                if rec.name == METADATA_NAME and METADATA_KEY in rec.metadata:
                    doc = load_yaml(rec.metadata[METADATA_KEY])
                    if isinstance(doc, dict):
                        metadata = doc
    except BagError:
        raise
    except OSError as exc:  # not the file's content: permission, I/O error, a folder ...
        raise BagError(f"{file}: cannot read the bag file: {exc.strerror or exc}") from None
    except Exception as exc:  # the mcap library raises many kinds on a bad file
        raise _corrupt(file, "truncated or corrupt MCAP file", exc) from None
    if header.profile != PROFILE:
        raise BagError(f"{file}: MCAP profile is {header.profile!r}, not {PROFILE!r}")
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
        where = f"{file}: topic {ch.topic!r}"
        schema = schemas.get(ch.schema_id)
        if schema is None:
            raise BagError(f"{where} has no schema (id {ch.schema_id})")
        if schema.encoding != SCHEMA_ENCODING:
            raise BagError(
                f"{where}: unknown schema encoding {schema.encoding!r} "
                f"(expected {SCHEMA_ENCODING!r})"
            )
        try:
            type_name = normalize_type_name(schema.name)
        except ValueError:
            raise BagError(f"{where}: unknown schema {schema.name!r} (not pkg/msg/Type)") from None
        if ch.message_encoding != MESSAGE_ENCODING:
            raise BagError(
                f"{where}: message encoding {ch.message_encoding!r}, expected {MESSAGE_ENCODING!r}"
            )
        qos = parse_qos_profiles(ch.metadata.get("offered_qos_profiles", ""), where)
        if ch.topic in topics:
            raise BagError(f"{where} appears on two channels")
        topics[ch.topic] = TopicInfo(
            name=ch.topic,
            type=type_name,
            count=int(counts.get(cid, 0)),
            qos=tuple(qos),
            definition=schema.data.decode("utf-8", errors="replace"),
            type_hash=ch.metadata.get("topic_type_hash", ""),
        )
    return topics
