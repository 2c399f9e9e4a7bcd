"""ROS 2 message definition texts in rosbag2's ``ros2msg`` schema form (SPEC section 7).

rosbag2 stores, as each MCAP schema's data, the "complete message definition" of the topic type:
the type's own ``.msg`` text first, then every type it depends on (recursively, depth first, each
type once, the dependencies of one file in sorted order), each preceded by a line of 80 ``=`` and
a line ``MSG: pkg/Type`` (rosbag2_cpp's ``LocalMessageDefinitionSource``). This module builds that
text from the ``.msg`` files of the installed message packages (``<prefix>/share/<pkg>/msg``, over
the ament prefixes and the venv's ``share/``), so a bag always carries the definitions of the
packages it was written with, the project's own ``trajset_msgs`` included.

No rclpy here: the texts are plain files.
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Final

from trajset_ros.core.errors import TrajsetError

SEPARATOR: Final[str] = "=" * 80
"""The line rosbag2 puts before each dependency's definition."""

SCHEMA_ENCODING: Final[str] = "ros2msg"
MESSAGE_ENCODING: Final[str] = "cdr"

PROJECT_TYPES: Final[tuple[str, ...]] = (
    "std_msgs/msg/String",
    "nav_msgs/msg/Odometry",
    "nav_msgs/msg/Path",
    "sensor_msgs/msg/PointCloud2",
    "std_msgs/msg/Float32MultiArray",
    "std_msgs/msg/UInt32MultiArray",
    "visualization_msgs/msg/MarkerArray",
    "diagnostic_msgs/msg/DiagnosticArray",
    "trajset_msgs/msg/AnchorSet",
)
"""Every topic type the project writes into MCAP files (converter and recorded node outputs)."""

_PRIMITIVES: Final[frozenset[str]] = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)
# rosbag2's MSG_FIELD_TYPE_REGEX: the first word of a line (array suffix allowed), then blanks.
_FIELD_TYPE_RE: Final[re.Pattern[str]] = re.compile(
    r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+"
)
_NAME_RE: Final[re.Pattern[str]] = re.compile(
    r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:([a-zA-Z][a-zA-Z0-9_]*)/)?([a-zA-Z][a-zA-Z0-9_]*)$"
)


class MessageDefinitionError(TrajsetError):
    """A type name that is not ``pkg/msg/Type`` or whose ``.msg`` file cannot be found."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` (or ``pkg/Type``) into package, namespace and name.

    Raises:
        MessageDefinitionError: the name has another form.
    """
    m = _NAME_RE.match(type_name)
    if m is None:
        raise MessageDefinitionError(f"message type name {type_name!r} is not 'pkg/msg/Type'")
    return m.group(1), m.group(2) or "msg", m.group(3)


def normalize_type_name(type_name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    pkg, ns, name = split_type_name(type_name)
    return f"{pkg}/{ns}/{name}"


def share_roots() -> list[Path]:
    """Folders that hold ``<pkg>/msg/*.msg`` of the installed message packages.

    The ament index prefixes (``AMENT_PREFIX_PATH``) first, then the Python prefix (the venv the
    PyPI ROS wheels install their ``share/`` into).
    """
    roots: list[Path] = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            roots.append(Path(prefix) / "share")
    roots.append(Path(sys.prefix) / "share")
    return [r for r in dict.fromkeys(roots) if r.is_dir()]


def find_msg_file(type_name: str, roots: Sequence[Path] | None = None) -> Path:
    """The installed ``.msg`` file of a type.

    Raises:
        MessageDefinitionError: no installed package has it (the message lists where it looked).
    """
    pkg, ns, name = split_type_name(type_name)
    tried = list(roots) if roots is not None else share_roots()
    for root in tried:
        path = root / pkg / ns / f"{name}.msg"
        if path.is_file():
            return path
    raise MessageDefinitionError(
        f"no .msg file for {type_name!r} in " + ", ".join(str(r) for r in tried)
    )


def msg_dependencies(text: str, package: str) -> list[str]:
    """Field types a ``.msg`` text refers to, as rosbag2 finds them, sorted.

    Args:
        text: the ``.msg`` file content.
        package: the file's package (for unqualified type names).

    Returns:
        ``pkg/Type`` names (rosbag2's form in the ``MSG:`` lines), in sorted order.
    """
    deps: set[str] = set()
    for m in _FIELD_TYPE_RE.finditer(text):
        typ = m.group(1)
        if typ in _PRIMITIVES:
            continue
        deps.add(typ if "/" in typ else f"{package}/{typ}")
    return sorted(deps)


def full_definition(type_name: str, roots: Sequence[Path] | None = None) -> str:
    r"""The complete ``ros2msg`` definition of a type, built from the installed ``.msg`` files.

    Mirrors rosbag2_cpp's ``LocalMessageDefinitionSource::get_full_text``: the root text, then
    for each dependency not seen yet (sorted per file, depth first) ``"\n" + SEPARATOR + "\n" +
    "MSG: pkg/Type\n"`` and that type's own full text.

    Args:
        type_name: ``pkg/msg/Type``.
        roots: share folders to search (default :func:`share_roots`).

    Returns:
        The definition text.
    """
    search = list(roots) if roots is not None else share_roots()
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise MessageDefinitionError(f"definition of {type_name!r} nests too deep")
        pkg, _, _ = split_type_name(name)
        text = find_msg_file(name, search).read_text(encoding="utf-8")
        out = text
        for dep in msg_dependencies(text, pkg):
            if dep not in seen:  # rosbag2 keys its seen set by the name as written
                seen.add(dep)
                out += f"\n{SEPARATOR}\nMSG: {dep}\n" + append(dep, depth - 1)
        return out

    return append(normalize_type_name(type_name), 50)


@cache
def project_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of a type from the installed packages (cached).

    Args:
        type_name: ``pkg/msg/Type`` (``pkg/Type`` accepted).

    Returns:
        The ``ros2msg`` text (:func:`full_definition`).

    Raises:
        MessageDefinitionError: no installed package has the type (or a type it uses).
    """
    return full_definition(normalize_type_name(type_name))


@cache
def type_hash(type_name: str, roots: tuple[Path, ...] | None = None) -> str:
    """The RIHS01 type hash of a type, from its installed ``.json`` type description.

    Jazzy's rosidl writes ``share/<pkg>/msg/<Type>.json`` with ``type_hashes``; rosbag2 records the
    hash as the channel's ``topic_type_hash``. Returns ``""`` when the file is absent.
    """
    name = normalize_type_name(type_name)
    pkg, ns, typ = split_type_name(name)
    for root in roots if roots is not None else share_roots():
        path = root / pkg / ns / f"{typ}.json"
        if path.is_file():
            doc = json.loads(path.read_text(encoding="utf-8"))
            for entry in doc.get("type_hashes", []):
                if entry.get("type_name") == name:
                    return str(entry["hash_string"])
    return ""
