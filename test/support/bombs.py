"""Compression bombs: small files that declare (and decompress to) huge inputs.

:func:`write_mcap_bomb` writes a valid rosbag2 MCAP file whose one chunk holds a
``std_msgs/msg/String`` of ``message_bytes`` (a 1 GB message in about 40 kB with zstd),
compressed as a stream so that making it costs no memory; ``declared`` lets the chunk lie
about its length (a record declaring little that decompresses to much). The file also carries
a small ``/av2/focal_track``-free topic, so a reader that skips the bomb topic still has work.
:func:`write_parquet_bomb` writes an AV2 scenario folder whose parquet holds ``rows`` copies
of the fixture's first row (20M rows in about 1.6 MB), with the fixture's map beside it.
"""

from __future__ import annotations

import shutil
import struct
import zlib
from pathlib import Path
from typing import Final

import lz4.frame  # type: ignore[import-untyped]
import zstandard
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Schema,
    Statistics,
)

from trajset_ros.bag.flushing import record_bytes
from trajset_ros.bag.metadata import LIBRARY, PROFILE, STREAM_QOS, dump_qos_profiles
from trajset_ros.bag.msg_defs import project_definition, type_hash
from trajset_ros.bag.reader import MAGIC

BOMB_TOPIC: Final[str] = "/bomb"
SMALL_TOPIC: Final[str] = "/small"
_PIECE: Final[int] = 1 << 20
_STRING: Final[str] = "std_msgs/msg/String"


def _message_head(channel_id: int, seq: int, t_ns: int, data_len: int) -> bytes:
    return struct.pack("<BQHIQQ", 0x05, 2 + 4 + 8 + 8 + data_len, channel_id, seq, t_ns, t_ns)


def _string_cdr_head(n: int) -> bytes:
    return b"\x00\x01\x00\x00" + struct.pack("<I", n + 1)


def _compress(pieces_head: bytes, fill: int, tail: bytes, compression: str) -> tuple[bytes, int]:
    """Compress ``head + fill zero bytes + tail`` as a stream; returns (data, crc32)."""
    crc = zlib.crc32(pieces_head)
    if compression == "zstd":
        cobj = zstandard.ZstdCompressor(level=3).compressobj()
        out = [cobj.compress(pieces_head)]
        push, finish = cobj.compress, cobj.flush
    else:
        lz = lz4.frame.LZ4FrameCompressor()
        out = [lz.begin(), lz.compress(pieces_head)]
        push, finish = lz.compress, lz.flush
    zero = bytes(_PIECE)
    left = fill
    while left > 0:
        part = zero if left >= _PIECE else bytes(left)
        crc = zlib.crc32(part, crc)
        out.append(push(part))
        left -= len(part)
    crc = zlib.crc32(tail, crc)
    out.append(push(tail))
    out.append(finish())
    return b"".join(out), crc


def write_mcap_bomb(
    path: Path,
    message_bytes: int,
    compression: str = "zstd",
    declared: int | None = None,
) -> Path:
    """Write a rosbag2 MCAP file with one chunk holding one message of ``message_bytes``.

    Args:
        path: the ``.mcap`` file to write.
        message_bytes: the bomb message's string length.
        compression: ``zstd`` or ``lz4``.
        declared: the uncompressed length the chunk record and index declare (default: true).

    Returns:
        ``path``.
    """
    t0 = 1_000_000_000
    qos = dump_qos_profiles([STREAM_QOS])
    meta = {"offered_qos_profiles": qos, "topic_type_hash": type_hash(_STRING)}
    schema = Schema(
        id=1, name=_STRING, encoding="ros2msg", data=project_definition(_STRING).encode()
    )
    channels = [
        Channel(id=1, schema_id=1, topic=SMALL_TOPIC, message_encoding="cdr", metadata=meta),
        Channel(id=2, schema_id=1, topic=BOMB_TOPIC, message_encoding="cdr", metadata=meta),
    ]
    small = _string_cdr_head(5) + b"hello\x00"
    small_rec = _message_head(1, 1, t0, len(small)) + small
    cdr_len = 8 + message_bytes + 1
    head = _message_head(2, 1, t0 + 1, cdr_len) + _string_cdr_head(message_bytes)
    data, crc = _compress(small_rec + head, message_bytes, b"\x00", compression)
    true_size = len(small_rec) + len(head) + message_bytes + 1
    size = true_size if declared is None else declared
    out = bytearray(MAGIC)
    out += record_bytes(Header(profile=PROFILE, library=LIBRARY))
    out += record_bytes(schema)
    for ch in channels:
        out += record_bytes(ch)
    chunk_start = len(out)
    out += record_bytes(
        Chunk(
            compression=compression,
            data=data,
            message_start_time=t0,
            message_end_time=t0 + 1,
            uncompressed_crc=crc,
            uncompressed_size=size,
        )
    )
    chunk_len = len(out) - chunk_start
    index_start = len(out)
    offsets = {}
    for cid, (t, off) in ((1, (t0, 0)), (2, (t0 + 1, len(small_rec)))):
        offsets[cid] = len(out)
        out += record_bytes(MessageIndex(channel_id=cid, records=[(t, off)]))
    index_len = len(out) - index_start
    out += record_bytes(DataEnd(data_section_crc=0))
    summary_start = len(out)
    out += record_bytes(schema)
    for ch in channels:
        out += record_bytes(ch)
    out += record_bytes(
        Statistics(
            attachment_count=0,
            channel_count=2,
            channel_message_counts={1: 1, 2: 1},
            chunk_count=1,
            message_count=2,
            message_end_time=t0 + 1,
            message_start_time=t0,
            metadata_count=0,
            schema_count=1,
        )
    )
    out += record_bytes(
        ChunkIndex(
            chunk_length=chunk_len,
            chunk_start_offset=chunk_start,
            compression=compression,
            compressed_size=len(data),
            message_end_time=t0 + 1,
            message_index_length=index_len,
            message_index_offsets=offsets,
            message_start_time=t0,
            uncompressed_size=size,
        )
    )
    out += record_bytes(Footer(summary_start=summary_start, summary_offset_start=0, summary_crc=0))
    out += MAGIC
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(out))
    return path


def write_parquet_bomb(scene_dir: Path, source: Path, rows: int) -> Path:
    """Write ``scene_dir/scenario_<id>.parquet`` of ``rows`` copies of ``source``'s first row.

    Args:
        scene_dir: the folder to create (the fixture's map JSON is copied beside it).
        source: a real ``scenario_<id>.parquet`` (its map JSON is beside it).
        rows: rows to write (in row groups of at most 1M, so that writing stays small).

    Returns:
        The parquet path.
    """
    import numpy as np
    import pyarrow.parquet as pq

    first = pq.ParquetFile(source).read().slice(0, 1)
    scene_dir.mkdir(parents=True, exist_ok=True)
    out = scene_dir / source.name
    group = min(rows, 1_000_000)
    block = first.take(np.zeros(group, dtype=np.int64))
    with pq.ParquetWriter(out, first.schema, compression="zstd") as writer:
        left = rows
        while left > 0:
            n = min(left, group)
            writer.write_table(block.slice(0, n), row_group_size=n)
            left -= n
    for m in source.parent.glob("log_map_archive_*.json"):
        shutil.copy(m, scene_dir / m.name)
    return out
