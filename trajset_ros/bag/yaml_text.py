"""The one YAML emitter of the bag tools, and the safe loader that reads YAML back.

rosbag2 writes its metadata (``metadata.yaml``, the ``serialized_metadata`` record and each
channel's ``offered_qos_profiles``) as yaml-cpp block-style YAML. :func:`dump_yaml` writes that
form for dicts, lists, str, int, float, bool and None; a test checks that PyYAML parses it back
to the same document. It is hand-written because PyYAML's representer is slow and its output
differs from yaml-cpp's (single-quoted strings).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any, Final

import yaml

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


def dump_yaml(doc: Any) -> str:
    """Block-style YAML of a document, one line per scalar, ending in a newline.

    Mappings keep their key order; a sequence under a key is not indented (as yaml-cpp writes
    it); empty mappings and sequences nested in the document are ``{}`` and ``[]``.

    Args:
        doc: nested dicts and lists of str, int, float, bool and None.

    Returns:
        The YAML text.
    """
    lines: list[str] = []
    _emit(doc, 0, lines)
    return "\n".join(lines) + "\n"


def load_yaml(text: str) -> Any:
    """Parse YAML with the safe loader (no object construction).

    Raises:
        yaml.YAMLError: the text is not YAML.
    """
    return yaml.load(text, Loader=_Loader)  # a safe loader
