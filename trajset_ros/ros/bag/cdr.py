"""CDR bytes of a message with its alignment padding zeroed, so a bag's bytes are reproducible.

``rclpy.serialization.serialize_message`` (rmw_fastrtps, Fast CDR) skips the padding that CDR
alignment puts before a 2-, 4- or 8-byte value without writing it: those bytes are whatever
the buffer held (heap leftovers: fragments of earlier strings). A bag converted twice from the
same scene then differs in them, though every message decodes equal. :func:`serialize` keeps
rclpy's bytes and zeroes exactly the padding, found by following the type's XCDR1 layout
(built once per type from its member type strings, nested messages inlined; alignment counted
from the end of the 4-byte encapsulation header) over the bytes; :func:`padding` lists where
it is (tests compare the result with rclpy's decoding).
"""

from __future__ import annotations

import struct
from typing import Any, Final

from rclpy.serialization import serialize_message

from trajset_ros.bag.errors import BagError
from trajset_ros.ros.bag.installed import message_class

ORIGIN: Final[int] = 4
"""Alignment is counted from the end of the encapsulation header."""
_SIZES: Final[dict[str, int]] = {
    **dict.fromkeys(("boolean", "octet", "uint8", "int8", "char"), 1),
    **dict.fromkeys(("int16", "uint16"), 2),
    **dict.fromkeys(("int32", "uint32", "float"), 4),
    **dict.fromkeys(("int64", "uint64", "double"), 8),
}
_U32: Final[struct.Struct] = struct.Struct("<I")

# A type's layout, flattened once (nested messages inlined): (code, size or element layout, n).
_FIXED, _STRING, _SEQ_BASIC, _SEQ_STRING, _SEQ_MSG, _ARRAY_STRING, _ARRAY_MSG = range(7)
_Layout = tuple[tuple[int, Any, int], ...]
_LAYOUTS: dict[str, _Layout] = {}
_BY_CLASS: dict[type, _Layout] = {}


def _type_class(type_name: str) -> Any:
    """The message class of ``pkg/Type`` (a member type string)."""
    return message_class(type_name, f"CDR layout of {type_name}")


def _layout(type_name: str, cls: Any = None) -> _Layout:
    """The flattened layout of a message type (``pkg/Type``), built once.

    From rosidl's member type strings: ``uint32``, ``string``, ``pkg/Type``, ``double[36]``,
    ``sequence<pkg/Type>``, ``sequence<uint8, 5>``.
    """
    if type_name in _LAYOUTS:
        return _LAYOUTS[type_name]
    cls = cls if cls is not None else _type_class(type_name)
    ops: list[tuple[int, Any, int]] = []

    def fixed(size: int, n: int) -> None:  # runs of one size merge: one alignment, then n
        if ops and ops[-1][0] == _FIXED and ops[-1][1] == size:
            ops[-1] = (_FIXED, size, ops[-1][2] + n)
        else:
            ops.append((_FIXED, size, n))

    for kind in cls.get_fields_and_field_types().values():
        if kind.startswith("sequence<"):
            inner = kind[len("sequence<") : -1].split(",")[0].strip()
            if inner in _SIZES:
                ops.append((_SEQ_BASIC, _SIZES[inner], 0))
            elif _is_string(inner):
                ops.append((_SEQ_STRING, 0, 0))
            else:
                ops.append((_SEQ_MSG, _layout(inner), 0))
        elif kind.endswith("]"):
            inner, _, count = kind[:-1].partition("[")
            if inner in _SIZES:
                fixed(_SIZES[inner], int(count))
            elif _is_string(inner):
                ops.append((_ARRAY_STRING, 0, int(count)))
            else:
                ops.append((_ARRAY_MSG, _layout(inner), int(count)))
        elif kind in _SIZES:
            fixed(_SIZES[kind], 1)
        elif _is_string(kind):
            ops.append((_STRING, 0, 0))
        elif "/" in kind:
            for op in _layout(kind):  # a nested message: its members inline
                if op[0] == _FIXED:
                    fixed(op[1], op[2])
                else:
                    ops.append(op)
        else:
            raise TypeError(f"CDR layout of {type_name}: unsupported member type {kind!r}")
    _LAYOUTS[type_name] = tuple(ops)
    return _LAYOUTS[type_name]


def _is_string(kind: str) -> bool:
    return kind == "string" or kind.startswith("string<=")


def _walk(ops: _Layout, data: bytes, pos: int, pads: list[tuple[int, int]]) -> int:
    """Follow a layout over ``data`` from ``pos`` (padding runs into ``pads``); the end."""
    for code, arg, n in ops:
        if code == _FIXED:
            if pad := -(pos - ORIGIN) % arg:
                pads.append((pos, pad))
                pos += pad
            pos += arg * n
            continue
        if code not in (_ARRAY_STRING, _ARRAY_MSG):  # a length first: a string or a sequence
            if pad := -(pos - ORIGIN) % 4:
                pads.append((pos, pad))
                pos += pad
            (n,) = _U32.unpack_from(data, pos)
            pos += 4
        if code == _STRING:
            pos += n  # the length counts the NUL
        elif code == _SEQ_BASIC:
            if n and (pad := -(pos - ORIGIN) % arg):
                pads.append((pos, pad))
                pos += pad
            pos += arg * n
        elif code in (_SEQ_STRING, _ARRAY_STRING):
            for _ in range(n):
                if pad := -(pos - ORIGIN) % 4:
                    pads.append((pos, pad))
                    pos += pad
                (k,) = _U32.unpack_from(data, pos)
                pos += 4 + k
        else:  # messages
            for _ in range(n):
                pos = _walk(arg, data, pos, pads)
    return pos


def padding(msg: Any, data: bytes) -> list[tuple[int, int]]:
    """(offset, length) of each padding run of ``data``, the CDR bytes of ``msg``.

    Raises:
        BagError: the walk does not end at the end of ``data`` (a layout not understood).
    """
    cls = type(msg)
    layout = _BY_CLASS.get(cls)
    if layout is None:
        layout = _BY_CLASS[cls] = _layout(f"{cls.__module__.split('.')[0]}/{cls.__name__}", cls)
    pads: list[tuple[int, int]] = []
    end = _walk(layout, data, ORIGIN, pads)
    tail = len(data) - end  # the serializer may pad the end to 4 bytes
    if not 0 <= tail < 4:
        raise BagError(f"CDR layout of {type(msg).__name__}: walked {end} of {len(data)} bytes")
    return [*pads, (end, tail)] if tail else pads


def serialize(msg: Any) -> bytes:
    """``serialize_message(msg)`` with every alignment padding byte zero."""
    data = serialize_message(msg)
    pads = padding(msg, data)
    if not pads:
        return data
    out = bytearray(data)
    for start, length in pads:
        out[start : start + length] = bytes(length)
    return bytes(out)
