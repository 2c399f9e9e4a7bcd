"""The node's output publishers and the publishing of one answer (SPEC section 6).

:class:`AnswerOutputs` owns the per-answer publishers (``~/output/<name>`` of
:data:`~trajset_ros.ros.topics.OUTPUTS`, reliable volatile, overridable ``qos_overrides``) and
the latched ``~/output/sets``. :meth:`AnswerOutputs.publish` sends one answer: each output only
while it has a subscriber, in the order docs/node.md lists (``anchor_selection``,
``anchor_set``, ``anchor_ids``, ``anchors``, ``anchor_cloud``, ``markers``, ``scene``). The node
wires it; the messages are made by :mod:`trajset_ros.ros.anchor_msgs` and
:mod:`trajset_ros.ros.selection_msgs`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.node import Node
from std_msgs.msg import ColorRGBA, Header

from trajset_ros.core.constants import NUM_FUTURE_STEPS
from trajset_ros.ros.anchor_msgs import (
    MARKER_NS_PREFIX,
    MarkerArrayEncoder,
    anchor_ids_buffer_msg,
    anchor_set_msg,
    anchors_buffer_msg,
    cloud_buffer_msg,
    line_list_points,
    marker_color,
    scene_msg,
)
from trajset_ros.ros.diagnostics import NodeCounters
from trajset_ros.ros.qos import SETS_QOS, own_copy, publisher_overrides, stream_qos
from trajset_ros.ros.selection_msgs import (
    anchor_selection_msg,
    ids_buffer,
    served_sets_msg,
    set_digests,
)
from trajset_ros.ros.topics import (
    OUTPUT_ANCHOR_SET,
    OUTPUT_ANCHORS,
    OUTPUT_CLOUD,
    OUTPUT_IDS,
    OUTPUT_MARKERS,
    OUTPUT_SCENE,
    OUTPUT_SELECTION,
    OUTPUT_SETS,
    OUTPUT_TYPES,
    OUTPUTS,
    SETS_TYPE,
    output_topic,
    private,
)
from trajset_ros.serve.result import AnchorResult
from trajset_ros.sets.artifacts import TrajectorySet


class AnswerOutputs:
    """The output publishers of one node (see the module docstring).

    Args:
        node: the node that publishes.
        output_depth: history depth of the per-answer outputs.
        counters: the node's counters (``published``, ``markers_published``, ``answered``,
            latency).
        map_frame: the frame of the poses (the ``AnchorSelection`` header's frame id).
    """

    def __init__(
        self, node: Node, output_depth: int, counters: NodeCounters, map_frame: str
    ) -> None:
        self.counters = counters
        self.map_frame = map_frame
        self.marker_encoder = MarkerArrayEncoder()
        self.markers_enabled = True
        self.max_marker_anchors = 50
        self.digests: dict[str, str] = {}
        self.pubs: dict[str, Any] = {
            key: node.create_publisher(
                OUTPUT_TYPES[key],
                private(output_topic(key)),
                stream_qos(output_depth),
                qos_overriding_options=publisher_overrides(),
            )
            for key in OUTPUTS
        }
        self.pub_sets = node.create_publisher(
            SETS_TYPE,
            private(output_topic(OUTPUT_SETS)),
            own_copy(SETS_QOS),
            qos_overriding_options=publisher_overrides(),
        )

    def warm_up(self, trajectories: Any) -> None:
        """Compile the marker encoder's kernel on one trajectory ``(1, 60, 2)``."""
        self.marker_encoder.encode(Header(), "", ColorRGBA(), line_list_points(trajectories, 1))

    def needs_xy(self, subs: Mapping[str, int]) -> bool:
        """Whether an answer must write the kept anchors (an output that carries them)."""
        markers = self.markers_enabled and subs[OUTPUT_MARKERS] > 0
        return subs[OUTPUT_ANCHOR_SET] > 0 or subs[OUTPUT_ANCHORS] > 0 or markers

    def subscribers(self) -> dict[str, int]:
        """Subscriptions per output now (the lazy outputs are built while > 0)."""
        return {k: int(pub.get_subscription_count()) for k, pub in self.pubs.items()}

    def set_digests(self, sets: Mapping[str, TrajectorySet]) -> None:
        """Keep the sha256 of the sets in force (the selections name them)."""
        self.digests = set_digests(sets)

    def publish_sets(
        self, sets: Mapping[str, TrajectorySet], manifest_path: str, stamp: Time
    ) -> None:
        """Publish the served sets on the latched ``~/output/sets`` (and keep their digests)."""
        self.set_digests(sets)
        self.pub_sets.publish(served_sets_msg(sets, manifest_path, stamp))
        self.counters.sets_published += 1

    def _send(self, key: str, msg: Any) -> None:
        self.pubs[key].publish(msg)
        self.counters.published[key] += 1

    def publish(
        self, result: AnchorResult, stamp: Time, subs: Mapping[str, int], t0: float
    ) -> None:
        """Publish one answer (valid or rejected; a rejected one: selection, set, scene only).

        Args:
            result: the service's answer.
            stamp: the input's stamp.
            subs: :meth:`subscribers` taken before the answer (``cloud`` was asked for then).
            t0: when the state was received (``perf_counter``), for the latency.
        """
        header = Header(stamp=stamp, frame_id=result.frame_id)
        selection_header = Header(stamp=stamp, frame_id=self.map_frame)
        if subs[OUTPUT_SELECTION]:
            self._send(
                OUTPUT_SELECTION, anchor_selection_msg(result, selection_header, self.digests)
            )
        anchor_set = anchor_set_msg(result, header) if subs[OUTPUT_ANCHOR_SET] else None
        if anchor_set is not None:
            self._send(OUTPUT_ANCHOR_SET, anchor_set)
        if result.valid:
            self._publish_lazy(result, header, subs, anchor_set)
            self.counters.answered += 1
            self.counters.answered_mode(result.dac_mode)
        if subs[OUTPUT_SCENE]:
            self._send(OUTPUT_SCENE, scene_msg(result, time.perf_counter() - t0))
        if result.valid:
            self.counters.latency.add(time.perf_counter() - t0)

    def _publish_lazy(
        self, result: AnchorResult, header: Header, subs: Mapping[str, int], anchor_set: Any
    ) -> None:
        xy, points, m = result.xy, result.cloud, result.k_kept
        if subs[OUTPUT_IDS]:  # reuse the AnchorSet's buffer when there is one
            ids = anchor_set.anchor_ids if anchor_set is not None else ids_buffer(result)
            self._send(OUTPUT_IDS, anchor_ids_buffer_msg(ids))
        if subs[OUTPUT_ANCHORS]:
            self._send(OUTPUT_ANCHORS, anchors_buffer_msg(xy, m))
        if points is not None:
            self._send(OUTPUT_CLOUD, cloud_buffer_msg(header, m, points))
        if self.markers_enabled and subs[OUTPUT_MARKERS]:
            kept = np.frombuffer(xy, dtype=np.float32).reshape(-1, NUM_FUTURE_STEPS, 2)
            self._send(
                OUTPUT_MARKERS,
                self.marker_encoder.encode(
                    header,
                    MARKER_NS_PREFIX + result.track_id,
                    marker_color(result.scene_type),
                    line_list_points(kept, self.max_marker_anchors),
                ),
            )
            self.counters.markers_published += 1
