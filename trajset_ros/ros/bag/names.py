"""Topic names given by the user (``bag record`` topics, ``bag play --remap`` targets).

rcl resolves and validates a name (``~``, substitutions, the node's namespace, ``--ros-args``
remaps); a name it refuses becomes a :class:`~trajset_ros.bag.errors.BagError` naming the
argument, instead of rcl's traceback.
"""

from __future__ import annotations

import re
from typing import Final

from rclpy.node import Node

from trajset_ros.bag.errors import BagError

_RCL_LOCATION: Final[re.Pattern[str]] = re.compile(r",? at /\S+:\d+")


def resolve_topic(node: Node, name: str, what: str) -> str:
    """The fully qualified topic name rcl makes of ``name`` for ``node``.

    Args:
        node: the node whose namespace and remap rules apply.
        name: the name as given.
        what: the argument it came from, for the error (``"topic"``, ``"--remap"``).

    Raises:
        BagError: rcl refuses the name.
    """
    try:
        return node.resolve_topic_name(name)
    except Exception as exc:  # rclpy's RCLError (a RuntimeError) or a NameValidationException
        reason = _RCL_LOCATION.sub("", str(exc)).replace("failed to resolve name: ", "")
        raise BagError(f"{what} {name!r}: invalid topic name ({reason.strip()})") from None
