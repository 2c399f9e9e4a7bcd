"""The QoS profiles of the node's topics (SPEC section 6), one home for every user.

The map is latched: reliable, transient local, keep-last depth 1, so a node that joins late still
receives the last map published. The profile is the rclpy form of the bag layer's
``LATCHED_QOS`` (what ``trajset bag from-av2`` records for the map and ``trajset bag play``
offers when it replays it). Track states and outputs are reliable and volatile.
"""

from __future__ import annotations

from typing import Final

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from trajset_ros.ros.bag.metadata import LATCHED_QOS
from trajset_ros.ros.bag.play import to_rclpy_qos

MAP_QOS: Final[QoSProfile] = to_rclpy_qos((LATCHED_QOS,))
"""``~/input/vector_map``: reliable, transient local, keep last 1."""


def stream_qos(depth: int) -> QoSProfile:
    """Reliable, volatile, keep-last ``depth``: the track input and the outputs.

    Args:
        depth: the history depth (``input_depth``, ``output_depth``).

    Returns:
        The profile.
    """
    return QoSProfile(  # type: ignore[no-untyped-call]
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
