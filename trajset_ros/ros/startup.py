"""A refused start, one line: rcl's own error, and a manifest that cannot be loaded.

``trajset_node`` (and its lifecycle variant) exits 2 on these with one line naming the fault,
never a traceback (``ros/node_process.py``). rclpy exports its ``RCLError`` nowhere public; it
is taken from the implementation singleton rclpy's own modules use (``rclpy.action``), not
from the private ``rclpy._rclpy_pybind11``.
"""

from __future__ import annotations

from typing import Final

from rclpy.impl.implementation_singleton import rclpy_implementation

from trajset_ros.ros.params import NodeSettings, ParameterError
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.sets.artifacts import ArtifactError

RCLError: Final[type[Exception]] = rclpy_implementation.RCLError
"""rcl's own error (bad ROS arguments, a refused name or remapping; a ``RuntimeError``)."""

# What loading a malformed manifest may raise besides ArtifactError (refused at start, exit 2).
_MANIFEST_ERRORS: Final[tuple[type[BaseException], ...]] = (
    OSError,
    ValueError,
    KeyError,
    TypeError,
    RecursionError,
    MemoryError,
)


def load_service(settings: NodeSettings) -> AnchorService:
    """The service of the node's settings: the manifest's served sets loaded.

    Raises:
        ArtifactError: the manifest or a set cannot be used (one line naming the path).
    """
    path = settings.manifest_path
    try:
        return AnchorService.from_manifest(path, settings.service)
    except (ArtifactError, ParameterError):
        raise
    except _MANIFEST_ERRORS as exc:
        raise ArtifactError(
            f"manifest_path '{path}': cannot load the manifest ({type(exc).__name__}: {exc})"
        ) from exc
