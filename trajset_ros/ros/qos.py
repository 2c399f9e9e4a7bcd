"""The QoS profiles of the node's topics (SPEC section 6), one home for every user.

- The map is latched: reliable, transient local, keep-last depth 1, so a node that joins late
  still receives the last map published. The profile is the rclpy form of the bag layer's
  ``LATCHED_QOS`` (what ``trajset bag from-av2`` records for the map and ``trajset bag play``
  offers when it replays it).
- Focal-track states are taken best effort (keep last ``input_depth``, volatile): a
  best-effort subscription matches a reliable publisher and a best-effort one
  (``SensorDataQoS``) alike, while a reliable subscription never matches a best-effort
  publisher. On one host nothing is lost in transport either way.
- The outputs are reliable and volatile; ``~/output/sets`` (the served sets) is latched like
  the map.

Every subscription and publisher takes the QoS overriding options: parameters
``qos_overrides.<topic>.{subscription,publisher}.{history,depth,reliability,durability}``
(in the params file) replace these defaults. A value rclpy refuses (``reliability: bogus``)
is refused as a ``ParameterError`` naming the parameter (the node exits 2, one line).
"""

from __future__ import annotations

import copy
from typing import Final

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSPolicyKind,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.qos_overriding_options import QoSOverridingOptions

from trajset_ros.bag.metadata import LATCHED_QOS
from trajset_ros.ros.bag.play import to_rclpy_qos

MAP_QOS: Final[QoSProfile] = to_rclpy_qos((LATCHED_QOS,))
"""``~/input/vector_map``: reliable, transient local, keep last 1."""
SETS_QOS: Final[QoSProfile] = to_rclpy_qos((LATCHED_QOS,))
"""``~/output/sets``: latched as the map (reliable, transient local, keep last 1)."""

OVERRIDABLE_POLICIES: Final[tuple[QoSPolicyKind, ...]] = (
    QoSPolicyKind.HISTORY,
    QoSPolicyKind.DEPTH,
    QoSPolicyKind.RELIABILITY,
    QoSPolicyKind.DURABILITY,
)
"""``QoSOverridingOptions.with_default_policies()`` (history, depth, reliability) + durability."""


def subscription_overrides() -> QoSOverridingOptions:
    """The QoS overriding options of both subscriptions.

    The policies of :data:`OVERRIDABLE_POLICIES` become read-only ``qos_overrides.*``
    parameters.
    """
    return QoSOverridingOptions(policy_kinds=OVERRIDABLE_POLICIES)


def own_copy(profile: QoSProfile) -> QoSProfile:
    """A copy of a shared profile for one endpoint with QoS overrides.

    rclpy applies ``qos_overrides.*`` to the profile object it is handed, in place: handing it
    a module constant (:data:`MAP_QOS`) would carry one node's overrides into every later user
    of the constant in the process.
    """
    return copy.copy(profile)


def publisher_overrides() -> QoSOverridingOptions:
    """The QoS overriding options of every publisher (the same policies as subscriptions)."""
    return QoSOverridingOptions(policy_kinds=OVERRIDABLE_POLICIES)


def track_qos(depth: int) -> QoSProfile:
    """``~/input/focal_track``: best effort, volatile, keep-last ``depth`` (``input_depth``)."""
    return QoSProfile(  # type: ignore[no-untyped-call]
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


def stream_qos(depth: int) -> QoSProfile:
    """Reliable, volatile, keep-last ``depth``: the outputs (``output_depth``).

    Args:
        depth: the history depth.

    Returns:
        The profile.
    """
    return QoSProfile(  # type: ignore[no-untyped-call]
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
