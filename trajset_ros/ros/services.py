"""The node's services: ``~/get_anchor_set`` and ``~/get_anchor_selection`` (SPEC section 6).

:class:`AnswerService` is one service callback: it answers the request's track state with the
node's service under the answer lock (one answer at a time, as on the topic), fills the
response, counts it (``service_requests``, ``service_rejected``) and never raises: a failure is
answered ``valid`` false, ``internal_error``; a request to a lifecycle node that is not active,
``inactive``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from nav_msgs.msg import Odometry
from std_msgs.msg import Header

from trajset_ros.ros.anchor_msgs import anchor_set_msg
from trajset_ros.ros.selection_msgs import anchor_selection_msg
from trajset_ros.ros.topics import (
    SELECTION_SERVICE_TYPE,
    SERVICE_GET_ANCHOR_SELECTION,
    SERVICE_GET_ANCHOR_SET,
    SERVICE_TYPE,
    private,
)
from trajset_ros.ros.track_msgs import track_query
from trajset_ros.serve.answer_loop import REJECT_INACTIVE, REJECT_INTERNAL
from trajset_ros.serve.result import AnchorResult


class AnswerService:
    """A service callback of ``node`` (see the module docstring).

    Args:
        node: the ``TrajsetNode`` (``service``, ``counters``, ``active``, ``outputs``).
        lock: the node's answer lock.
        fill: fills the response from an answer and the request's Odometry.
        refuse: marks the response not valid with a reason.
        xy: the response carries the placed anchors (False: the kept ids only, none written).
    """

    def __init__(
        self,
        node: Any,
        lock: Any,
        fill: Callable[[Any, AnchorResult, Odometry, Any], None],
        refuse: Callable[[Any, str], None],
        xy: bool = True,
    ) -> None:
        self.node, self.lock, self.fill, self.refuse, self.xy = node, lock, fill, refuse, xy

    def __call__(self, request: Any, response: Any) -> Any:
        """Answer one request (the rclpy service callback)."""
        node = self.node
        node.counters.service_requests += 1
        valid = False
        try:
            if not node.active:
                self.refuse(response, REJECT_INACTIVE)
            else:
                with self.lock:
                    result = node.service.answer(track_query(request.track), xy=self.xy)
                self.fill(node, result, request.track, response)
                valid = result.valid
        except Exception as exc:  # never crash on input; nothing presented as valid
            node._log_once(REJECT_INTERNAL, f"could not answer a request: {exc!r}")
            self.refuse(response, REJECT_INTERNAL)
        if not valid:
            node.counters.service_rejected += 1
        return response


def fill_anchor_set(node: Any, result: AnchorResult, track: Odometry, response: Any) -> None:
    """``GetAnchorSet`` response: the AnchorSet the topic would carry, valid, reason."""
    header = Header(stamp=track.header.stamp, frame_id=result.frame_id)
    response.anchor_set = anchor_set_msg(result, header)
    response.valid = result.valid
    response.reason = result.reason or ""


def refuse_anchor_set(response: Any, reason: str) -> None:
    """``GetAnchorSet`` response not valid, with the reason."""
    response.valid, response.reason = False, reason
    response.anchor_set.reason = reason


def fill_selection(node: Any, result: AnchorResult, track: Odometry, response: Any) -> None:
    """``GetAnchorSelection`` response: the AnchorSelection the topic would carry."""
    header = Header(stamp=track.header.stamp, frame_id=node.service.settings.map_frame)
    response.selection = anchor_selection_msg(result, header, node.outputs.digests)


def refuse_selection(response: Any, reason: str) -> None:
    """``GetAnchorSelection`` response not valid, with the reason."""
    response.selection.valid, response.selection.reason = False, reason


def answer_services(node: Any, lock: Any) -> tuple[Any, Any]:
    """Create ``~/get_anchor_set`` and ``~/get_anchor_selection`` on ``node`` (the lock shared)."""
    anchor_set = node.create_service(
        SERVICE_TYPE,
        private(SERVICE_GET_ANCHOR_SET),
        AnswerService(node, lock, fill_anchor_set, refuse_anchor_set),
    )
    selection = node.create_service(
        SELECTION_SERVICE_TYPE,
        private(SERVICE_GET_ANCHOR_SELECTION),
        AnswerService(node, lock, fill_selection, refuse_selection, xy=False),
    )
    return anchor_set, selection
