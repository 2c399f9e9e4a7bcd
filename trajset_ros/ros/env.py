"""Keep DDS on this host: set the discovery range and a domain id before rclpy is imported.

Every entry point that starts rclpy (the node, the bag player and recorder, benchmarks, demos)
calls :func:`ensure_local_dds` first. An explicit ``ROS_DOMAIN_ID`` in the environment is kept;
otherwise one is derived from the process id so that concurrent runs do not see each other.
It also points Fast DDS at the package's profile (``config/fastdds_profiles.xml``: a 10 ms
writer heartbeat, so a fragment lost under load is repaired in about 10 ms, not 3 s) unless the
environment already names a profile file.
"""

from __future__ import annotations

import contextlib
import os
from typing import Final

from trajset_ros.core.resources import config_path

LOCALHOST: Final[str] = "LOCALHOST"
_DOMAIN_BASE: Final[int] = 20
_DOMAIN_SPAN: Final[int] = 80  # ids 20..99: inside the Linux-safe 0..101 range
DDS_PROFILE_NAME: Final[str] = "fastdds_profiles.xml"
# Fast DDS 2.x reads the first, 3.x the second.
DDS_PROFILE_ENV: Final[tuple[str, str]] = (
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    "FASTDDS_DEFAULT_PROFILES_FILE",
)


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
    ensure_dds_profile()
    return int(os.environ["ROS_DOMAIN_ID"])


def ensure_dds_profile() -> str | None:
    """Point Fast DDS at the package's profile unless a profile file is already named.

    Returns:
        The profile file in force (the user's or the package's), None when neither is set
        (the package's file not found: Fast DDS defaults, a 3 s heartbeat).
    """
    for key in DDS_PROFILE_ENV:
        if os.environ.get(key):
            return os.environ[key]
    with contextlib.suppress(FileNotFoundError):
        path = str(config_path(DDS_PROFILE_NAME))
        for key in DDS_PROFILE_ENV:
            os.environ[key] = path
        return path
    return None
