"""Keep DDS on this host: set the discovery range and a domain id before rclpy is imported.

Every entry point that starts rclpy (the node, the bag player and recorder, benchmarks, demos)
calls :func:`ensure_local_dds` first. An explicit ``ROS_DOMAIN_ID`` in the environment is kept;
otherwise one is derived from the process id so that concurrent runs do not see each other.
"""

from __future__ import annotations

import os
from typing import Final

LOCALHOST: Final[str] = "LOCALHOST"
_DOMAIN_BASE: Final[int] = 20
_DOMAIN_SPAN: Final[int] = 80  # ids 20..99: inside the Linux-safe 0..101 range


def ensure_local_dds(domain_id: int | None = None) -> int:
    """Restrict DDS discovery to localhost and pick a ROS domain id.

    Args:
        domain_id: the id to use; default: ``ROS_DOMAIN_ID`` if set, else one derived from
            the process id.

    Returns:
        The domain id in force.
    """
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = LOCALHOST
    os.environ.pop("ROS_STATIC_PEERS", None)
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    elif "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN_BASE + os.getpid() % _DOMAIN_SPAN)
    return int(os.environ["ROS_DOMAIN_ID"])
