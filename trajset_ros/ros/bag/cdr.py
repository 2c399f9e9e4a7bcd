"""CDR bytes of a message with its alignment padding zeroed, so a bag's bytes are reproducible.

``rclpy.serialization.serialize_message`` (rmw_fastrtps, Fast CDR) skips the padding that CDR
alignment puts before a 2-, 4- or 8-byte value without writing it: those bytes are whatever
the buffer held (heap leftovers: fragments of earlier strings). A bag converted twice from the
same scene then differs in them, though every message decodes equal. :func:`serialize` keeps
rclpy's bytes and zeroes exactly the padding, found by walking the message's type
(``SLOT_TYPES``) along the XCDR1 layout (alignment relative to the end of the 4-byte
encapsulation header); :func:`padding` lists where it is (tests compare the result with rclpy's
decoding).
"""

from __future__ import annotations

import struct
from typing import Any, Final

from rclpy.serialization import serialize_message
from rosidl_parser.definition import (  # type: ignore[import-untyped]
    AbstractNestedType,
    AbstractSequence,
    AbstractString,
    AbstractWString,
    BasicType,
    NamespacedType,
)

ORIGIN: Final[int] = 4
"""Alignment is counted from the end of the encapsulation header."""
_SIZES: Final[dict[str, int]] = {
    **dict.fromkeys(("boolean", "octet", "uint8", "int8", "char"), 1),
    **dict.fromkeys(("int16", "uint16"), 2),
    **dict.fromkeys(("int32", "uint32", "float"), 4),
    **dict.fromkeys(("int64", "uint64", "double"), 8),
}
_U32: Final[struct.Struct] = struct.Struct("<I")


class _Walk:
    """The padding runs of one serialized message, found field by field."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = ORIGIN
        self.pads: list[tuple[int, int]] = []

    def align(self, size: int) -> None:
        pad = -(self.pos - ORIGIN) % size
        if pad:
            self.pads.append((self.pos, pad))
            self.pos += pad

    def count(self) -> int:
        self.align(4)
        (n,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return int(n)

    def message(self, msg: Any) -> None:
        for name, kind in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True):
            self.value(getattr(msg, name), kind)

    def value(self, value: Any, kind: Any) -> None:
        if isinstance(kind, BasicType):
            size = _SIZES[kind.typename]
            self.align(size)
            self.pos += size
        elif isinstance(kind, AbstractString):
            n = self.count()  # the length counts the NUL
            self.pos += n
        elif isinstance(kind, AbstractWString):
            n = self.count()
            self.pos += 4 * n
        elif isinstance(kind, NamespacedType):
            self.message(value)
        elif isinstance(kind, AbstractNestedType):
            n = len(value)
            if isinstance(kind, AbstractSequence):
                n = self.count()
            inner = kind.value_type
            if isinstance(inner, BasicType):
                if n:
                    self.align(_SIZES[inner.typename])
                    self.pos += n * _SIZES[inner.typename]
            else:
                for item in value:
                    self.value(item, inner)
        else:
            raise TypeError(f"CDR layout: unsupported member type {kind!r}")


def padding(msg: Any, data: bytes) -> list[tuple[int, int]]:
    """(offset, length) of each padding run of ``data``, the CDR bytes of ``msg``.

    Raises:
        ValueError: the walk does not end at the end of ``data`` (a layout not understood).
    """
    walk = _Walk(data)
    walk.message(msg)
    tail = len(data) - walk.pos  # the serializer may pad the end to 4 bytes
    if not 0 <= tail < 4:
        raise ValueError(
            f"CDR layout of {type(msg).__name__}: walked {walk.pos} of {len(data)} bytes"
        )
    return [*walk.pads, (walk.pos, tail)] if tail else walk.pads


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
