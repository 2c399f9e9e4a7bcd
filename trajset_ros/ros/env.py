"""The DDS environment, set before rclpy is imported (SPEC section 8).

Two policies, one function each:

- :func:`use_user_dds`: the production entry points (``trajset_node``, ``trajset bag``).
  They behave like any ROS 2 tool: ``ROS_DOMAIN_ID``, ``ROS_STATIC_PEERS``,
  ``ROS_AUTOMATIC_DISCOVERY_RANGE`` and the Fast DDS profile variables are left exactly as the
  user's environment gives them (unset: rcl's and Fast DDS's own defaults). The package's
  profile is used only when asked for: ``TRAJSET_DDS_PROFILE=1`` (and no profile file named).
- :func:`ensure_local_dds`: tests, benchmarks and the demo. Discovery is pinned to
  ``LOCALHOST``, ``ROS_STATIC_PEERS`` is removed, and the domain is the one the environment
  names or else one reserved for this process by ``domain_coordinator`` (a port held until
  the process exits), so concurrent runs on one host do not see each other. Child processes
  inherit the variables, so a test's node process joins the test's domain. They also point
  Fast DDS at the package's profile (``config/fastdds_profiles.xml``: a 10 ms writer
  heartbeat, so a fragment lost under load is repaired in about 10 ms, not 3 s) unless the
  environment already names a profile file.
"""

from __future__ import annotations

import contextlib
import os
from typing import Final

from trajset_ros.core.resources import config_path

LOCALHOST: Final[str] = "LOCALHOST"
DISCOVERY_RANGE_ENV: Final[str] = "ROS_AUTOMATIC_DISCOVERY_RANGE"
DOMAIN_ENV: Final[str] = "ROS_DOMAIN_ID"
STATIC_PEERS_ENV: Final[str] = "ROS_STATIC_PEERS"
DDS_PROFILE_NAME: Final[str] = "fastdds_profiles.xml"
USE_PROFILE_ENV: Final[str] = "TRAJSET_DDS_PROFILE"
"""Set to ``1`` (or ``true``/``yes``/``on``) to have an entry point use the package's profile."""
_TRUE: Final[frozenset[str]] = frozenset({"1", "true", "yes", "on"})
# Fast DDS 2.x reads the first, 3.x the second.
DDS_PROFILE_ENV: Final[tuple[str, str]] = (
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    "FASTDDS_DEFAULT_PROFILES_FILE",
)

# The domain reservation of this process (domain_coordinator holds a port while it is open).
_RESERVATION: contextlib.ExitStack | None = None


def use_user_dds() -> dict[str, str | None]:
    """The DDS environment of a production entry point: the user's, untouched.

    Nothing is set or removed, except that ``TRAJSET_DDS_PROFILE=1`` points Fast DDS at the
    package's profile when no profile file is named (:func:`ensure_dds_profile`).

    Returns:
        The discovery range, domain id and static peers in force (None: unset, rcl's default).
    """
    if os.environ.get(USE_PROFILE_ENV, "").strip().lower() in _TRUE:
        ensure_dds_profile()
    return {k: os.environ.get(k) for k in (DISCOVERY_RANGE_ENV, DOMAIN_ENV, STATIC_PEERS_ENV)}


def reserve_domain_id() -> int:
    """A ROS domain id (1..100) no other coordinated process on this host holds.

    The reservation (``domain_coordinator.domain_id``) lasts until this process exits; a second
    call returns the same id.

    Raises:
        RuntimeError: every id is taken.
    """
    global _RESERVATION
    if _RESERVATION is None:
        from domain_coordinator import domain_id

        stack = contextlib.ExitStack()
        reserved = int(stack.enter_context(domain_id()))
        _RESERVATION = stack
        os.environ[DOMAIN_ENV] = str(reserved)
    return int(os.environ[DOMAIN_ENV])


def ensure_local_dds(domain_id: int | None = None) -> int:
    """Tests, benchmarks, the demo: localhost discovery and a domain of their own.

    Args:
        domain_id: the id to use; default: ``ROS_DOMAIN_ID`` if set, else a reserved one
            (:func:`reserve_domain_id`).

    Returns:
        The domain id in force.
    """
    os.environ[DISCOVERY_RANGE_ENV] = LOCALHOST
    os.environ.pop(STATIC_PEERS_ENV, None)
    if domain_id is not None:
        os.environ[DOMAIN_ENV] = str(domain_id)
    elif not os.environ.get(DOMAIN_ENV):
        reserve_domain_id()
    ensure_dds_profile()
    return int(os.environ[DOMAIN_ENV])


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
