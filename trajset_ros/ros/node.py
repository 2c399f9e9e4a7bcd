"""``trajset_node``: scene-specific anchor sets for focal tracks, online (SPEC section 6).

Subscribes to the AV2 vector map (``~/input/vector_map``, ``std_msgs/String``, latched) and to
focal-track states (``~/input/focal_track``, ``nav_msgs/Odometry``; several tracks may share
the topic, ``child_frame_id`` names the track). Each track state is answered on its own: the
scene is classified on the cached lane graph (Algorithm 1), the set served for the scene type
is placed at the track's pose and pruned for driving-area compliance, and the outputs are
published in this order: ``~/output/anchor_ids``, ``~/output/anchors``, ``~/output/anchor_cloud``,
``~/output/markers`` (when enabled and subscribed), ``~/output/scene``. A rejected input (no map
yet, NaN pose, track off the map, wrong frame, no track id) publishes only ``~/output/scene`` with
``"valid": false``, ``"scene_type": "unknown"`` and the reason. ``/diagnostics`` is published
about once per second.

This is the rclpy shell: parameters are declared up front (:mod:`trajset_ros.ros.params`), the
callbacks convert messages and call :class:`trajset_ros.serve.anchor_service.AnchorService`.
Run: ``trajset_node --ros-args --params-file config/trajset_node.yaml -p manifest_path:=DIR``
(or ``python -m trajset_ros.node``; the entry point is :mod:`trajset_ros.node`). See docs/node.md.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import (
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from std_msgs.msg import ColorRGBA, Header, String

from trajset_ros.core.constants import NUM_FUTURE_STEPS, SCENE_TYPES
from trajset_ros.ros.anchor_msgs import (
    MARKER_NS_PREFIX,
    MarkerArrayEncoder,
    anchor_ids_msg,
    anchor_messages,
    line_list_points,
    marker_color,
    scene_msg,
)
from trajset_ros.ros.diagnostics import REJECT_INTERNAL, LatencyWindow, NodeCounters
from trajset_ros.ros.params import ParameterError, declare_parameters, node_settings
from trajset_ros.ros.qos import MAP_QOS, stream_qos
from trajset_ros.ros.topics import (
    DIAGNOSTICS_TYPE,
    INPUT_MAP,
    INPUT_TRACK,
    NODE_NAME,
    OUTPUT_ANCHORS,
    OUTPUT_CLOUD,
    OUTPUT_IDS,
    OUTPUT_MARKERS,
    OUTPUT_SCENE,
    OUTPUT_TYPES,
    TOPIC_DIAGNOSTICS,
    output_topic,
    private,
)
from trajset_ros.ros.track_msgs import track_query
from trajset_ros.serve.anchor_service import AnchorService, MapRejectedError
from trajset_ros.sets.artifacts import ArtifactError

DIAGNOSTICS_DEPTH = 10


class TrajsetNode(Node):
    """The online node (see the module docstring and docs/node.md).

    Args:
        node_name: the node's name.
        **kwargs: passed to ``rclpy.node.Node`` (``context``, ``parameter_overrides``,
            ``namespace``, ``cli_args``, ...).

    Raises:
        ParameterError: a parameter value is refused (the message names it).
        ArtifactError: the manifest or one of its served sets cannot be loaded.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        t_start = time.perf_counter()
        super().__init__(node_name, **kwargs)
        self.params: dict[str, Any] = declare_parameters(self)
        self.settings = node_settings(self.params)
        self.service = AnchorService.from_manifest(
            self.settings.manifest_path, self.settings.service
        )
        self.counters = NodeCounters(LatencyWindow(self.settings.latency_window))
        self._marker_encoder = MarkerArrayEncoder()
        self._logged_causes: set[str] = set()

        def publisher(name: str) -> Any:
            qos = stream_qos(self.settings.output_depth)
            return self.create_publisher(OUTPUT_TYPES[name], private(output_topic(name)), qos)

        self.pub_anchors = publisher(OUTPUT_ANCHORS)
        self.pub_cloud = publisher(OUTPUT_CLOUD)
        self.pub_ids = publisher(OUTPUT_IDS)
        self.pub_scene = publisher(OUTPUT_SCENE)
        self.pub_markers = publisher(OUTPUT_MARKERS)
        self.pub_diag = self.create_publisher(
            DIAGNOSTICS_TYPE, TOPIC_DIAGNOSTICS, DIAGNOSTICS_DEPTH
        )
        # The map is built in its own callback group: with a multi-threaded executor, tracks
        # keep being answered on the old map while a new one is built, then one swap.
        self._map_group = MutuallyExclusiveCallbackGroup()  # type: ignore[no-untyped-call]
        self.sub_map = self.create_subscription(
            String, private(INPUT_MAP), self._on_map, MAP_QOS, callback_group=self._map_group
        )
        self.sub_track = self.create_subscription(
            Odometry, private(INPUT_TRACK), self._on_track, stream_qos(self.settings.input_depth)
        )
        self.diag_timer = self.create_timer(
            self.settings.diagnostics_period_s, self.publish_diagnostics
        )
        self.startup_seconds = time.perf_counter() - t_start
        # Ready: sets loaded. The compiled kernels (numba cache) load in the background while
        # the node waits for its map; the first map callback waits for them.
        self.warm_seconds: float | None = None
        self._warm_thread = threading.Thread(
            target=self._warm_up, args=(t_start,), name="trajset_warm_up", daemon=True
        )
        self._warm_thread.start()
        sets = ", ".join(f"{t}={s.name} (K={s.size})" for t, s in self.service.sets.items())
        self._log().info(
            f"ready in {self.startup_seconds * 1e3:.0f} ms: sets {sets}; waiting for a map on "
            f"{self.sub_map.topic_name}"
        )

    def _warm_up(self, t_start: float) -> None:
        try:
            self.service.warm_up()
            local = self.service.sets[SCENE_TYPES[0]].trajectories[:1]
            anchor_messages(local, np.zeros(1, np.uint32), (0.0, 0.0, 0.0), True, Header())
            self._marker_encoder.encode(Header(), "", ColorRGBA(), line_list_points(local, 1))
        except Exception as exc:  # a failed warm-up only costs the first answer time
            self._log().warning(f"kernel warm-up failed: {exc!r}")
        self.warm_seconds = time.perf_counter() - t_start

    def destroy_node(self) -> None:
        """Destroy the node and stop the kernel helper threads."""
        self.service.close()
        super().destroy_node()  # type: ignore[no-untyped-call]

    def wait_warm(self, timeout: float | None = None) -> bool:
        """Wait until the kernels are loaded; True when they are."""
        self._warm_thread.join(timeout)
        return not self._warm_thread.is_alive()

    def _log(self) -> Any:
        return self.get_logger()  # type: ignore[no-untyped-call]

    def _log_once(self, cause: str, text: str) -> None:
        if cause in self._logged_causes:
            return
        self._logged_causes.add(cause)
        self._log().warning(f"{text} [{cause}: logged once, counted in /diagnostics]")

    # ----------------------------------------------------------------------------- callbacks
    def _on_map(self, msg: String) -> None:
        self.counters.maps_received += 1
        self.wait_warm()
        try:
            state = self.service.load_map_json(msg.data, source=self.sub_map.topic_name)
        except MapRejectedError as exc:
            self.counters.maps_rejected[exc.cause] += 1
            kept = self.service.map_state
            keep = f"keeping map {kept.map_id}" if kept is not None else "no map yet"
            self._log_once(f"map:{exc.cause}", f"map refused ({keep}): {exc}")
            return
        except Exception as exc:  # never crash on input
            self.counters.maps_rejected["invalid_map"] += 1
            self._log_once("map:build_error", f"map refused, could not build it: {exc!r}")
            return
        vm = state.vector_map
        self._log().info(
            f"map {state.map_id}: {len(vm.lanes)} lanes, {len(vm.drivable_areas)} drivable "
            f"areas, built in {state.build_seconds * 1e3:.0f} ms"
        )

    def _on_track(self, msg: Odometry) -> None:
        t0 = time.perf_counter()
        try:
            self._answer(msg, t0)
        except Exception as exc:  # never crash on input; nothing presented as valid
            self.counters.reject(REJECT_INTERNAL)
            self._log_once(REJECT_INTERNAL, f"could not answer a track state: {exc!r}")

    def _answer(self, msg: Odometry, t0: float) -> None:
        query = track_query(msg)
        result = self.service.answer(query)
        if not result.valid:
            cause = result.reason or REJECT_INTERNAL
            self.counters.reject(cause)
            self._log_once(
                cause,
                f"track {query.track_id!r} (frame {query.frame_id!r}, pose "
                f"({query.x:.2f}, {query.y:.2f}, yaw {query.yaw:.3f})) not answered: {cause}",
            )
            self.pub_scene.publish(scene_msg(result, time.perf_counter() - t0))
            return
        header = Header(stamp=msg.header.stamp, frame_id=result.frame_id)
        anchors, cloud = anchor_messages(
            result.local_set,
            result.anchor_ids,
            result.pose,
            result.placed,
            header,
            pool=self.service.pool,
            parts=self.service.settings.kernel_threads,
        )
        self.pub_ids.publish(anchor_ids_msg(result.anchor_ids))
        self.pub_anchors.publish(anchors)
        self.pub_cloud.publish(cloud)
        if self.settings.markers_enabled and self.pub_markers.get_subscription_count() > 0:
            kept = np.frombuffer(anchors.data, dtype=np.float32).reshape(-1, NUM_FUTURE_STEPS, 2)
            self.pub_markers.publish(
                self._marker_encoder.encode(
                    header,
                    MARKER_NS_PREFIX + result.track_id,
                    marker_color(result.scene_type),
                    line_list_points(kept, self.settings.max_marker_anchors),
                )
            )
            self.counters.markers_published += 1
        self.counters.answered += 1
        self.pub_scene.publish(scene_msg(result, time.perf_counter() - t0))
        self.counters.latency.add(time.perf_counter() - t0)

    # ----------------------------------------------------------------------------- diagnostics
    def publish_diagnostics(self) -> None:
        """Publish one ``DiagnosticArray`` on ``/diagnostics``."""
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [
            self.counters.status(
                self.service, f"{self.get_name()}: anchor sets", self.get_fully_qualified_name()
            )
        ]
        self.pub_diag.publish(arr)


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``trajset_node``: run the node until interrupted.

    Args:
        args: command line (default ``sys.argv``), ROS arguments included.

    Returns:
        Exit code: 0, or 2 when a parameter or the manifest is refused.
    """
    rclpy.init(args=list(args) if args is not None else sys.argv)
    try:
        try:
            node = TrajsetNode()
        except (ParameterError, ArtifactError) as exc:
            rclpy.logging.get_logger(NODE_NAME).error(str(exc))  # type: ignore[no-untyped-call]
            return 2
        threads = node.settings.executor_threads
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
