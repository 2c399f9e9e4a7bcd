"""The ``trajset_node`` process: rclpy initialised, the node made, the executor spun.

Exit code 0, or 2 when the ROS arguments, a parameter or the manifest is refused (one line on
stderr or the node's log, no traceback).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import rclpy
from rclpy.exceptions import NameValidationException
from rclpy.executors import (
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)

from trajset_ros.core.errors import TrajsetError
from trajset_ros.ros.node import TrajsetNode
from trajset_ros.ros.startup import RCLError
from trajset_ros.ros.topics import NODE_NAME


def main(args: Sequence[str] | None = None, lifecycle: bool = False) -> int:
    """Console script ``trajset_node``: run the node until interrupted.

    Args:
        args: command line (default ``sys.argv``), ROS arguments included.
        lifecycle: run the lifecycle node (``trajset_ros.ros.lifecycle_node``): it waits
            unconfigured for its lifecycle manager (``ros2 lifecycle set ... configure``).

    Returns:
        Exit code: 0, or 2 when the ROS arguments, a parameter or the manifest is refused
        (one line on stderr naming it, no traceback).
    """
    try:
        rclpy.init(args=list(args) if args is not None else sys.argv)
    except RCLError as exc:  # e.g. "-p manifest_path:=" (an empty value is written:='')
        print(f"{NODE_NAME}: invalid ROS arguments: {_rcl_message(exc)}", file=sys.stderr)
        return 2
    try:
        try:
            node = _lifecycle_node() if lifecycle else TrajsetNode()
        except (TrajsetError, RCLError, NameValidationException) as exc:
            # ParameterError, ArtifactError, a bad remapped name: one line, no traceback.
            text = _rcl_message(exc) if isinstance(exc, RCLError) else str(exc)
            rclpy.logging.get_logger(NODE_NAME).error(text)  # type: ignore[no-untyped-call]
            return 2
        threads = int(node.get_parameter("executor_threads").value)
        executor: SingleThreadedExecutor | MultiThreadedExecutor = (
            SingleThreadedExecutor() if threads == 1 else MultiThreadedExecutor(num_threads=threads)
        )
        executor.add_node(node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.shutdown()
            node.destroy_node()
    finally:
        if rclpy.utilities.ok():
            rclpy.shutdown()
    return 0


def _lifecycle_node() -> TrajsetNode:
    from trajset_ros.ros.lifecycle_node import TrajsetLifecycleNode

    return TrajsetLifecycleNode()


def _rcl_message(exc: BaseException) -> str:
    """The rcl error text without its source location (``..., at /project/src/...``)."""
    return str(exc).split(", at /", 1)[0].replace("Error: error not set", "").strip(" .")
