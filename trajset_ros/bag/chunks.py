"""An MCAP file's messages, every chunk checked against the budget before it is decompressed.

The mcap library decompresses a chunk whole, whatever length it declares (an lz4 chunk even
beyond it), so a 123 kB file can hold a 1 GB message. Here a chunk is refused, naming the
file, its offset and the ``mcap_chunk`` budget (:mod:`trajset_ros.core.budget`), when its
chunk index or its record declares more; the decompressor is then asked for at most the
declared length plus one byte, so a chunk that lies about its length is found without
producing more. A message longer than the ``mcap_message`` budget is refused as it is
parsed, and no record is read whose declared length exceeds the file or the budgets.
No rclpy here.
"""

from __future__ import annotations

import heapq
import io
import struct
import zlib
from collections.abc import Collection, Iterator, Mapping
from pathlib import Path
from typing import IO, Any, Final

import lz4.frame  # type: ignore[import-untyped]
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary

from trajset_ros.bag.errors import BagError
from trajset_ros.core.budget import MIB, current_budget, over_budget

_RECORD_HEAD: Final[struct.Struct] = struct.Struct("<BQ")
_CHUNK_SLACK: Final[int] = 1 * MIB
"""Bytes a compressed chunk record may exceed the chunk budget by (headers, incompressible)."""


def record_size_limit() -> int:
    """The largest record the reader reads: a chunk (compressed) or a message."""
    budget = current_budget()
    return max(budget.mcap_chunk, budget.mcap_message) + _CHUNK_SLACK


def check_chunk_indexes(file: Path, summary: Summary) -> None:
    """Refuse a file whose chunk indexes declare a chunk beyond the budget (reads nothing).

    Raises:
        BagError: naming the file, the chunk's offset and the limit.
    """
    for ci in summary.chunk_indexes:
        _check_declared(file, f"chunk at offset {ci.chunk_start_offset}", ci.uncompressed_size)


def _check_declared(file: Path, where: str, size: int) -> None:
    problem = over_budget("mcap_chunk", size, f"{where} decompresses to")
    if problem is not None:
        raise BagError(f"{file}: {problem}")


def _decompress(file: Path, where: str, chunk: Chunk) -> bytes:
    """The chunk's records, never more than its declared (and admitted) length."""
    _check_declared(file, where, chunk.uncompressed_size)
    n = chunk.uncompressed_size
    if chunk.compression == "zstd":
        with zstandard.ZstdDecompressor().stream_reader(chunk.data) as reader:
            parts, got = [], 0
            while got <= n:
                part = reader.read(n + 1 - got)
                if not part:
                    break
                parts.append(part)
                got += len(part)
            data = b"".join(parts)
    elif chunk.compression == "lz4":
        data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=n + 1)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise BagError(f"{file}: {where}: unknown compression {chunk.compression!r}")
    if len(data) != n:
        more = "more" if len(data) > n else "less"
        raise BagError(f"{file}: {where}: decompresses to {more} than its declared {n} bytes")
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise BagError(f"{file}: {where}: CRC mismatch (corrupt data)")
    return data


def chunk_records(file: Path, where: str, chunk: Chunk) -> list[Channel | Message]:
    """The channels and messages of one chunk record, after the budget checks (module doc).

    Args:
        file: the bag file (for messages).
        where: the chunk, as messages name it (``"chunk at offset 123"``).
        chunk: the record, as read (compressed).
    """
    data = _decompress(file, where, chunk)
    plain = Chunk(
        compression="",
        data=data,
        message_end_time=chunk.message_end_time,
        message_start_time=chunk.message_start_time,
        uncompressed_crc=0,
        uncompressed_size=len(data),
    )
    out = [r for r in breakup_chunk(plain) if isinstance(r, (Channel, Message))]
    for m in out:
        if isinstance(m, Message):
            check_message(file, m)
    return out


def check_message(file: Path, message: Message) -> None:
    """Refuse a message whose data exceeds the ``mcap_message`` budget."""
    problem = over_budget(
        "mcap_message", len(message.data), f"a message on channel {message.channel_id} holds"
    )
    if problem is not None:
        raise BagError(f"{file}: {problem}")


def _read_chunk_at(fh: IO[bytes], file: Path, ci: ChunkIndex, size: int) -> Chunk:
    fh.seek(ci.chunk_start_offset)
    head = fh.read(_RECORD_HEAD.size)
    if len(head) != _RECORD_HEAD.size:
        raise BagError(f"{file}: chunk at offset {ci.chunk_start_offset}: beyond the file's end")
    opcode, length = _RECORD_HEAD.unpack(head)
    if opcode != Opcode.CHUNK:
        raise BagError(f"{file}: no chunk record at offset {ci.chunk_start_offset}")
    if length > size - ci.chunk_start_offset - _RECORD_HEAD.size or length > record_size_limit():
        raise BagError(
            f"{file}: chunk at offset {ci.chunk_start_offset} declares {length} bytes, "
            "more than the file or the budget holds"
        )
    body = fh.read(length)
    chunk: Chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
    return chunk


def iter_messages(
    fh: IO[bytes],
    file: Path,
    summary: Summary | None,
    topics: Collection[str] | None,
) -> Iterator[tuple[Channel, Message]]:
    """(channel, message) of the selected topics, in log-time order where the file is indexed.

    Chunks are opened lazily, when their first message is due (as the mcap library's
    ``SeekingReader`` does); a file without chunk indexes is read linearly.

    Raises:
        BagError: a chunk or message beyond the budget, or a damaged chunk.
        McapError and others: a damaged file (the caller names it).
    """
    fh.seek(0, io.SEEK_END)
    size = fh.tell()
    channels: Mapping[int, Channel] = summary.channels if summary is not None else {}
    if summary is None or not summary.chunk_indexes:
        yield from _linear(fh, file, topics)
        return
    wanted = {cid for cid, ch in channels.items() if topics is None or ch.topic in topics}
    heap: list[tuple[int, int, int, int, Any]] = []
    for ci in summary.chunk_indexes:
        if topics is not None and not wanted.intersection(ci.message_index_offsets):
            continue
        heap.append((ci.message_start_time, 0, ci.chunk_start_offset, 0, ci))
    heapq.heapify(heap)
    while heap:
        _, is_message, offset, _, item = heapq.heappop(heap)
        if is_message:
            yield channels[item.channel_id], item
            continue
        chunk = _read_chunk_at(fh, file, item, size)
        for i, m in enumerate(chunk_records(file, f"chunk at offset {offset}", chunk)):
            if isinstance(m, Message) and m.channel_id in wanted:
                heapq.heappush(heap, (m.log_time, 1, offset, i, m))


def _linear(
    fh: IO[bytes], file: Path, topics: Collection[str] | None
) -> Iterator[tuple[Channel, Message]]:
    fh.seek(0)
    channels: dict[int, Channel] = {}
    reader = StreamReader(fh, emit_chunks=True, record_size_limit=record_size_limit())
    n_chunks = 0
    for record in reader.records:
        records: list[Any] = [record]
        if isinstance(record, Chunk):
            n_chunks += 1
            records = chunk_records(file, f"chunk {n_chunks}", record)
        for r in records:
            if isinstance(r, Channel):
                channels[r.id] = r
            elif isinstance(r, Message):
                check_message(file, r)
                ch = channels.get(r.channel_id)
                if ch is not None and (topics is None or ch.topic in topics):
                    yield ch, r
