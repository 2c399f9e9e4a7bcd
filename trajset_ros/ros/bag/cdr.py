"""CDR bytes of a message with its alignment padding zeroed, so a bag's bytes are reproducible.

``rclpy.serialization.serialize_message`` (rmw_fastrtps, Fast CDR) skips the padding that CDR
alignment puts before a 2-, 4- or 8-byte value without writing it: those bytes are whatever
the buffer held (heap leftovers: fragments of earlier strings). A bag converted twice from the
same scene then differs in them, though every message decodes equal. :func:`serialize` keeps
rclpy's bytes and zeroes exactly the padding, found by walking the message's type
(its member type strings) along the XCDR1 layout (alignment relative to the end of the 4-byte
encapsulation header); :func:`padding` lists where it is (tests compare the result with rclpy's
decoding).
"""

from __future__ import annotations

import struct
from typing import Any, Final

from rclpy.serialization import serialize_message

ORIGIN: Final[int] = 4
"""Alignment is counted from the end of the encapsulation header."""
_SIZES: Final[dict[str, int]] = {
    **dict.fromkeys(("boolean", "octet", "uint8", "int8", "char"), 1),
    **dict.fromkeys(("int16", "uint16"), 2),
    **dict.fromkeys(("int32", "uint32", "float"), 4),
    **dict.fromkeys(("int64", "uint64", "double"), 8),
}
_U32: Final[struct.Struct] = struct.Struct("<I")
_BASIC, _STRING, _MSG, _ARRAY, _SEQ = range(5)
_Op = tuple[int, str, int, int]
"""(kind, member, size: of a basic value or element, -1 string elements, 0 messages; length)"""
_OPS: dict[type, list[_Op]] = {}
_FIXED: dict[type, bool] = {}
_PLANS: dict[tuple[type, int], tuple[list[tuple[int, int]], int]] = {}
"""Per fixed-layout type (no string, no sequence inside) and start alignment (mod 8): its
padding runs (relative) and size, so a pose or a stamp is laid out once per process."""


def _element(kind: str) -> tuple[int, int]:
    """(op kind, size) of one element type: a basic value's size, -1 a string, 0 a message."""
    if kind in _SIZES:
        return _BASIC, _SIZES[kind]
    if kind == "string" or kind.startswith("string<="):
        return _STRING, -1
    if "/" in kind:
        return _MSG, 0
    raise TypeError(f"CDR layout: unsupported member type {kind!r}")  # wstring: none here


def _ops(msg: Any) -> list[_Op]:
    """The members of ``msg``'s type as layout operations (compiled once per type).

    The member types are rosidl's type strings (``get_fields_and_field_types``): ``uint32``,
    ``string``, ``pkg/Type``, ``double[36]`` (an array), ``sequence<pkg/Type>`` or
    ``sequence<uint8, 5>`` (a sequence).
    """
    cls = type(msg)
    if cls not in _OPS:
        ops: list[_Op] = []
        for name, kind in cls.get_fields_and_field_types().items():
            if kind.startswith("sequence<"):
                inner = kind[len("sequence<") : -1].split(",")[0].strip()
                ops.append((_SEQ, name, _element(inner)[1], 0))
            elif kind.endswith("]"):
                inner, _, length = kind[:-1].partition("[")
                ops.append((_ARRAY, name, _element(inner)[1], int(length)))
            else:
                op, size = _element(kind)
                ops.append((op, name, size, 0))
        _OPS[cls] = ops
    return _OPS[cls]


def _fixed(msg: Any) -> bool:
    """Whether a message's layout holds no string and no sequence (its size is its type's)."""
    cls = type(msg)
    if cls not in _FIXED:
        _FIXED[cls] = all(
            op == _BASIC
            or (op == _ARRAY and size > 0)
            or (op == _MSG and _fixed(getattr(msg, name)))
            for op, name, size, _ in _ops(msg)
        )
    return _FIXED[cls]


def _walk(msg: Any, data: bytes, pos: int, pads: list[tuple[int, int]]) -> int:
    """Lay out ``msg`` from ``pos`` (padding runs appended to ``pads``); the end position."""
    if _fixed(msg):
        key = (type(msg), (pos - ORIGIN) % 8)
        if key not in _PLANS:
            sub: list[tuple[int, int]] = []
            start = ORIGIN + key[1]
            end = _walk_members(msg, data, start, sub)
            _PLANS[key] = ([(at - start, n) for at, n in sub], end - start)
        rel, size = _PLANS[key]
        pads.extend((pos + at, n) for at, n in rel)
        return pos + size
    return _walk_members(msg, data, pos, pads)


def _walk_members(msg: Any, data: bytes, pos: int, pads: list[tuple[int, int]]) -> int:
    for op, name, size, length in _ops(msg):
        if op == _BASIC:
            if pad := -(pos - ORIGIN) % size:
                pads.append((pos, pad))
                pos += pad
            pos += size
        elif op == _MSG:
            pos = _walk(getattr(msg, name), data, pos, pads)
        else:  # a string, or an array / sequence of elements
            if op == _ARRAY:
                n = length
            else:
                if pad := -(pos - ORIGIN) % 4:
                    pads.append((pos, pad))
                    pos += pad
                (n,) = _U32.unpack_from(data, pos)
                pos += 4
                if op == _STRING:
                    pos += n  # the length counts the NUL
                    continue
            if size > 0:  # basic elements, packed after one alignment
                if n and (pad := -(pos - ORIGIN) % size):
                    pads.append((pos, pad))
                    pos += pad
                pos += n * size
            elif size < 0:  # strings
                for _ in range(n):
                    if pad := -(pos - ORIGIN) % 4:
                        pads.append((pos, pad))
                        pos += pad
                    (k,) = _U32.unpack_from(data, pos)
                    pos += 4 + k
            else:
                for item in getattr(msg, name):
                    pos = _walk(item, data, pos, pads)
    return pos


def padding(msg: Any, data: bytes) -> list[tuple[int, int]]:
    """(offset, length) of each padding run of ``data``, the CDR bytes of ``msg``.

    Raises:
        ValueError: the walk does not end at the end of ``data`` (a layout not understood).
    """
    pads: list[tuple[int, int]] = []
    end = _walk(msg, data, ORIGIN, pads)
    tail = len(data) - end  # the serializer may pad the end to 4 bytes
    if not 0 <= tail < 4:
        raise ValueError(f"CDR layout of {type(msg).__name__}: walked {end} of {len(data)} bytes")
    return [*pads, (end, tail)] if tail else pads


def serialize(msg: Any) -> bytes:
    """``serialize_message(msg)`` with every alignment padding byte zero."""
    data = serialize_message(msg)
    pads = padding(msg, data)
    if not pads:
        return bytes(data)
    out = bytearray(data)
    for start, length in pads:
        out[start : start + length] = bytes(length)
    return bytes(out)
