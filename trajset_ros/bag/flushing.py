"""An MCAP writer whose file is a valid MCAP after every flush: recordings that survive a kill.

:class:`FlushingMcapWriter` offers the part of ``mcap.writer.Writer`` that
:class:`~trajset_ros.bag.writer.BagWriter` uses. Messages collect in one chunk in memory;
:meth:`FlushingMcapWriter.flush` (called by the recorder at a bounded interval, and whenever
the chunk reaches its size) appends the new schema and channel records, the compressed chunk
and its message indexes, followed by a footer without summary (``summary_start`` 0) and the
closing magic, in ONE positional write over the previous footer. A process killed at any
moment (SIGKILL ends a process between system calls, never within a write to a regular file)
leaves either the file before that write or the file after it: both are complete MCAP files
that ``rosbags`` reads (it scans a file without summary) and that ``mcap`` reads linearly. Only
the messages since the last flush are lost. :meth:`finish` writes the full summary (schemas,
channels, statistics, chunk and metadata indexes) as rosbag2 does. Durable against a killed
process, not against power loss (no fsync per flush; the recorder fsyncs at close).
"""

from __future__ import annotations

import os
import time
import zlib
from dataclasses import dataclass, field
from typing import Final

import lz4.frame  # type: ignore[import-untyped]
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)
from mcap.writer import CompressionType

MAGIC: Final[bytes] = b"\x89MCAP0\r\n"
DEFAULT_FLUSH_INTERVAL_S: Final[float] = 1.0
"""Longest time a recorded message waits in memory before it is in the file (``bag record``)."""


def record_bytes(*records: McapRecord) -> bytes:
    """The serialized bytes of MCAP records, in order."""
    b = RecordBuilder()
    for rec in records:
        rec.write(b)
    return bytes(b.end())  # type: ignore[no-untyped-call]


@dataclass
class _Pending:
    """The chunk being filled."""

    body: bytearray = field(default_factory=bytearray)
    index: dict[int, list[tuple[int, int]]] = field(default_factory=dict)
    start: int | None = None
    end: int = 0


class FlushingMcapWriter:
    """Append-only MCAP writer on a file descriptor (module docstring).

    Args:
        fd: a file descriptor open for writing, at an empty regular file.
        chunk_size: flush when the chunk's uncompressed records reach this many bytes.
        compression: chunk compression.
    """

    def __init__(
        self,
        fd: int,
        chunk_size: int = 1024 * 1024,
        compression: CompressionType = CompressionType.NONE,
    ) -> None:
        self._fd = fd
        self._chunk_size = chunk_size
        self._compression = {
            CompressionType.NONE: "",
            CompressionType.LZ4: "lz4",
            CompressionType.ZSTD: "zstd",
        }[CompressionType(compression)]
        self._end = 0  # where the data section ends (the provisional footer starts)
        self._new: list[McapRecord] = []  # schema / channel records not yet in the file
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._pending = _Pending()
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}
        self._start_time: int | None = None
        self._end_time = 0
        self._metadata: list[Metadata] = []
        self.last_flush = time.monotonic()

    def _write_at_end(self, data: bytes, keep: int) -> None:
        """Write ``data`` over the provisional footer; the first ``keep`` bytes are data."""
        view = memoryview(data)
        pos = self._end
        while view:
            n = os.pwrite(self._fd, view, pos)
            view, pos = view[n:], pos + n
        self._end += keep

    def start(self, profile: str = "", library: str = "") -> None:
        """Write the magic, the header and a provisional footer."""
        head = MAGIC + record_bytes(Header(profile=profile, library=library))
        self._write_at_end(head + self._footer(0), len(head))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema (written at the next flush); returns its id."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._new.append(schema)
        return schema.id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        """Add a channel (written at the next flush); returns its id."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata),
        )
        self._channels.append(channel)
        self._new.append(channel)
        self._counts[channel.id] = 0
        return channel.id

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        """Add one message to the chunk in memory (flushed when the chunk is full)."""
        p = self._pending
        p.index.setdefault(channel_id, []).append((log_time, len(p.body)))
        p.body += record_bytes(
            Message(
                channel_id=channel_id,
                log_time=log_time,
                data=data,
                publish_time=publish_time,
                sequence=sequence,
            )
        )
        p.start = log_time if p.start is None else min(p.start, log_time)
        p.end = max(p.end, log_time)
        self._counts[channel_id] += 1
        self._start_time = log_time if self._start_time is None else min(self._start_time, log_time)
        self._end_time = max(self._end_time, log_time)
        if len(p.body) >= self._chunk_size:
            self.flush()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Add a metadata record (written at :meth:`finish`)."""
        self._metadata.append(Metadata(name=name, metadata=dict(data)))

    def flush(self) -> None:
        """Append new schemas, channels and the pending chunk, then a footer (one write)."""
        self.last_flush = time.monotonic()
        out = bytearray(record_bytes(*self._new))
        self._new.clear()
        p = self._pending
        if p.body:
            body = bytes(p.body)
            if self._compression == "zstd":
                data = zstandard.ZstdCompressor().compress(body)
            elif self._compression == "lz4":
                data = lz4.frame.compress(body)
            else:
                data = body
            chunk_start = self._end + len(out)
            out += record_bytes(
                Chunk(
                    compression=self._compression,
                    data=data,
                    message_start_time=p.start or 0,
                    message_end_time=p.end,
                    uncompressed_crc=zlib.crc32(body),
                    uncompressed_size=len(body),
                )
            )
            chunk_length = self._end + len(out) - chunk_start
            offsets: dict[int, int] = {}
            index_start = self._end + len(out)
            for cid, recs in sorted(p.index.items()):
                offsets[cid] = self._end + len(out)
                out += record_bytes(MessageIndex(channel_id=cid, records=recs))
            self._chunk_indexes.append(
                ChunkIndex(
                    chunk_length=chunk_length,
                    chunk_start_offset=chunk_start,
                    compression=self._compression,
                    compressed_size=len(data),
                    message_end_time=p.end,
                    message_index_length=self._end + len(out) - index_start,
                    message_index_offsets=offsets,
                    message_start_time=p.start or 0,
                    uncompressed_size=len(body),
                )
            )
            self._pending = _Pending()
        if out:
            self._write_at_end(bytes(out) + self._footer(0), len(out))

    def finish(self) -> None:
        """Flush, then write the metadata, the data end and the summary (the final footer)."""
        self.flush()
        out = bytearray()
        for rec in self._metadata:
            offset = self._end + len(out)
            data = record_bytes(rec)
            out += data
            self._metadata_indexes.append(MetadataIndex(offset, len(data), rec.name))
        out += record_bytes(DataEnd(data_section_crc=0))
        summary_start = self._end + len(out)
        stats = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=dict(self._counts),
            chunk_count=len(self._chunk_indexes),
            message_count=sum(self._counts.values()),
            message_end_time=self._end_time,
            message_start_time=self._start_time or 0,
            metadata_count=len(self._metadata),
            schema_count=len(self._schemas),
        )
        out += record_bytes(
            *self._schemas, *self._channels, stats, *self._chunk_indexes, *self._metadata_indexes
        )
        self._write_at_end(bytes(out) + self._footer(summary_start), len(out))

    @staticmethod
    def _footer(summary_start: int) -> bytes:
        footer = Footer(summary_start=summary_start, summary_offset_start=0, summary_crc=0)
        return record_bytes(footer) + MAGIC
