"""``trajset_node`` as an rclpy lifecycle node (managed node, REP 2002 / nav2-style bring-up).

The same node as :class:`~trajset_ros.ros.node.TrajsetNode`, started unconfigured:

- construction declares the parameters only (``ros2 param set`` works before configure);
- ``configure`` loads the manifest and makes the endpoints, threads and kernels (a refused
  parameter or manifest: the transition fails with one logged line, the node stays
  unconfigured);
- ``activate`` starts answering; a track state received while configured but inactive is
  counted (``rejected.inactive``) and not answered, a service request gets ``valid`` false,
  reason ``inactive``;
- ``deactivate`` stops answering; ``cleanup`` (and ``shutdown``) release everything ``configure``
  made, so the node can be configured again.

Run: ``trajset_lifecycle_node --ros-args -p manifest_path:=DIR`` (entry point
:func:`trajset_ros.node.lifecycle_main`), then drive it with ``ros2 lifecycle set /trajset_node
configure`` / ``activate`` or a lifecycle manager (nav2's ``lifecycle_manager``).
"""

from __future__ import annotations

import threading
import time
from typing import Any

from rclpy.exceptions import NameValidationException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from trajset_ros.core.errors import TrajsetError
from trajset_ros.ros.node import TrajsetNode
from trajset_ros.ros.params import declare_parameters, read_parameters
from trajset_ros.ros.startup import RCLError
from trajset_ros.ros.topics import NODE_NAME


class TrajsetLifecycleNode(TrajsetNode, LifecycleNode):
    """``trajset_node``, managed (see the module docstring).

    Args:
        node_name: the node's name.
        **kwargs: passed to ``rclpy.lifecycle.LifecycleNode``.

    Raises:
        ParameterError: a parameter of the wrong type or out of its range (at construction).
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        LifecycleNode.__init__(self, node_name, **kwargs)
        self._answer_lock = threading.Lock()
        self.active = False
        try:
            self.params: dict[str, Any] = declare_parameters(self)
        except BaseException:
            LifecycleNode.destroy_node(self)  # type: ignore[no-untyped-call]
            raise

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the manifest, make the endpoints and threads (FAILURE: refused, one line)."""
        try:
            self.params = read_parameters(self)
            self._bring_up(time.perf_counter())
        except (TrajsetError, RCLError, NameValidationException) as exc:
            self._log().error(f"configure refused: {exc}")
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start answering track states."""
        self.active = True
        self._log().info("active: answering track states")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop answering (states are counted ``rejected.inactive``)."""
        self.active = False
        self._log().info("inactive: track states are counted, not answered")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release what ``configure`` made (sets, map, endpoints, threads)."""
        self.active = False
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release everything, from any state."""
        self.active = False
        self._release()
        return TransitionCallbackReturn.SUCCESS
