"""``trajset_node``: scene-specific anchor sets for focal tracks, online (SPEC section 6).

Maps come on ``~/input/vector_map`` (latched), track states on ``~/input/focal_track``
(``nav_msgs/Odometry``, ``child_frame_id`` names the track). Each state goes to the answer loop
(``serve/answer_loop.py``): classified on the cached lane graph (Algorithm 1), the set of its
scene type placed at its pose and pruned for DAC, the outputs published (``ros/outputs.py``)
while they have subscribers. This module wires the ROS-free parts (``serve/``: the service, the
answer loop, live swaps, the map builder) to endpoints; ``ros/node_process.py`` runs it.
See docs/node.md.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from nav_msgs.msg import Odometry
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import NameValidationException
from rclpy.node import Node
from std_msgs.msg import String

from trajset_ros.core.constants import SCENE_TYPES
from trajset_ros.core.errors import TrajsetError
from trajset_ros.ros import topics
from trajset_ros.ros.diagnostics import DIAGNOSTICS_DEPTH, LatencyWindow, NodeCounters
from trajset_ros.ros.live_params import LiveParameters
from trajset_ros.ros.outputs import AnswerOutputs
from trajset_ros.ros.params import ParameterError, declare_parameters, node_settings
from trajset_ros.ros.qos import MAP_QOS, own_copy, subscription_overrides, track_qos
from trajset_ros.ros.services import answer_services
from trajset_ros.ros.startup import RCLError, load_service
from trajset_ros.ros.track_msgs import track_query
from trajset_ros.ros.waiting import waiting_messages
from trajset_ros.serve.answer_loop import REJECT_INTERNAL, AnswerLoop, not_answered
from trajset_ros.serve.live import LiveService
from trajset_ros.serve.map_builder import MapBuilder, MapBuildOutcome


class TrajsetNode(Node):
    """The online node (module docstring, docs/node.md).

    Args:
        node_name: the node's name.
        **kwargs: for ``rclpy.node.Node`` (``context``, ``parameter_overrides``, ...).

    Raises:
        ParameterError: a parameter value is refused (the message names it).
        ArtifactError: the manifest or one of its served sets cannot be loaded.
    """

    active: bool = True
    """Whether track states are answered (the lifecycle node: only while active)."""
    _up: bool = False

    def __init__(self, node_name: str = topics.NODE_NAME, **kwargs: Any) -> None:
        t_start = time.perf_counter()
        super().__init__(node_name, **kwargs)
        # One answer at a time: the answer loop, the services and the live swaps share it.
        self._answer_lock = threading.Lock()
        try:
            self.params: dict[str, Any] = declare_parameters(self)
            self._bring_up(t_start)
        except BaseException:
            # A refused start destroys its rcl node here, not in a garbage collection later.
            Node.destroy_node(self)  # type: ignore[no-untyped-call]
            raise

    def _bring_up(self, t_start: float) -> None:
        """Settings, sets, endpoints and threads from the parameter values (``self.params``)."""
        self.settings = node_settings(self.params)
        self.service = load_service(self.settings)
        self.counters = NodeCounters(latency=LatencyWindow(self.settings.latency_window))
        self._logged_causes: set[str] = set()
        self.loop: AnswerLoop[Odometry] = AnswerLoop(
            self._answer,
            lambda msg: str(msg.child_frame_id),
            self._answer_lock,
            self.counters,
            max_tracks=self.settings.input_depth,
            drain=self._waiting_states,
            active=lambda: self.active,
            warn=self._log_once,
        )
        self.inbox = self.loop.inbox
        try:
            self._create_endpoints()
        except BaseException:
            self._destroy_endpoints()
            self.loop.close()
            self.service.close()
            raise
        now = self.get_clock().now().to_msg()
        self.outputs.publish_sets(self.service.sets, self.settings.manifest_path, now)
        # Maps and manifests are built off the answering thread, swapped in between answers.
        self.live = LiveService(self.service, self._answer_lock)
        self.map_builder = MapBuilder(self.live, on_done=self._on_map_built)
        self.live_params = LiveParameters(self)
        period = self.settings.diagnostics_period_s
        self.timer_diag = self.create_timer(period, self.publish_diagnostics)
        self.startup_seconds = time.perf_counter() - t_start
        # Ready: sets loaded; the kernels load in the background (the first map waits).
        self.warm_seconds: float | None = None
        self._warm_thread = threading.Thread(
            target=self._warm_up, args=(t_start,), name="trajset_warm_up", daemon=True
        )
        self._warm_thread.start()
        self._up = True
        sets = ", ".join(f"{t}={s.name} (K={s.size})" for t, s in self.service.sets.items())
        self._log().info(
            f"ready in {self.startup_seconds * 1e3:.0f} ms: sets {sets}; waiting for a map on "
            f"{self.sub_map.topic_name}"
        )

    def _create_endpoints(self) -> None:
        """Publishers, services and subscriptions (a refused QoS override: ParameterError)."""
        try:
            self.outputs = AnswerOutputs(
                self, self.settings.output_depth, self.counters, self.service.settings.map_frame
            )
            self.outputs.markers_enabled = self.settings.markers_enabled
            self.outputs.max_marker_anchors = self.settings.max_marker_anchors
            # The map callback group of its own: a multi-threaded executor keeps serving the
            # subscriptions while a map message is handed over.
            self.sub_map = self.create_subscription(
                String,
                topics.private(topics.INPUT_MAP),
                self._on_map,
                own_copy(MAP_QOS),
                callback_group=MutuallyExclusiveCallbackGroup(),  # type: ignore[no-untyped-call]
                qos_overriding_options=subscription_overrides(),
            )
            self.sub_track = self.create_subscription(
                Odometry,
                topics.private(topics.INPUT_TRACK),
                self.loop.submit,
                track_qos(self.settings.input_depth),
                qos_overriding_options=subscription_overrides(),
                event_callbacks=SubscriptionEventCallbacks(message_lost=self._on_lost),
            )
        except (TrajsetError, RCLError, NameValidationException):
            raise
        except Exception as exc:  # rclpy refusing a qos_overrides.* value
            raise ParameterError(f"qos_overrides (a params file entry): {exc}") from exc
        self.pub_diag = self.create_publisher(
            topics.DIAGNOSTICS_TYPE, topics.TOPIC_DIAGNOSTICS, DIAGNOSTICS_DEPTH
        )
        self.srv_set, self.srv_selection = answer_services(self, self._answer_lock)

    def _warm_up(self, t_start: float) -> None:
        try:
            self.service.warm_up()
            self.outputs.warm_up(self.service.sets[SCENE_TYPES[0]].trajectories[:1])
        except Exception as exc:  # a failed warm-up only costs the first answer time
            self._log().warning(f"kernel warm-up failed: {exc!r}")
        self.warm_seconds = time.perf_counter() - t_start

    def _release(self) -> None:
        """Stop the answering, map and kernel helper threads; destroy the endpoints."""
        if not self._up:
            return
        self._up = False
        self.remove_on_set_parameters_callback(self.live_params.on_set)
        self.loop.close(timeout=5.0)
        self.map_builder.close(timeout=5.0)
        self.live_params.wait_loaded(timeout=5.0)
        self.service.close()
        self._destroy_endpoints()

    def _destroy_endpoints(self) -> None:
        """Destroy what :meth:`_create_endpoints` made so far (the timer first: it publishes)."""
        how: dict[str, Callable[[Any], Any]] = {"timer": self.destroy_timer}
        how |= {"sub": self.destroy_subscription, "srv": self.destroy_service}
        how["pub"] = self.destroy_publisher
        for name in ("timer_diag", "sub_track", "sub_map", "srv_set", "srv_selection", "pub_diag"):
            if (entity := self.__dict__.pop(name, None)) is not None:
                how[name.split("_")[0]](entity)
        outputs = self.__dict__.pop("outputs", None)
        for pub in (*outputs.pubs.values(), outputs.pub_sets) if outputs is not None else ():
            self.destroy_publisher(pub)

    def destroy_node(self) -> None:
        """Destroy the node and stop the answering and kernel helper threads."""
        self._release()
        super().destroy_node()  # type: ignore[no-untyped-call]

    def wait_warm(self, timeout: float | None = None) -> bool:
        """Wait until the kernels are loaded; True when they are."""
        self._warm_thread.join(timeout)
        return not self._warm_thread.is_alive()

    def _log(self) -> Any:
        return self.get_logger()  # type: ignore[no-untyped-call]

    def _log_once(self, cause: str, text: str) -> None:
        if cause not in self._logged_causes:
            self._logged_causes.add(cause)
            self._log().warning(f"{text} [{cause}: logged once, counted in /diagnostics]")

    def _on_lost(self, info: Any) -> None:
        """The track subscription's message-lost event: DDS lost states before we saw them."""
        self.counters.lost = int(info.total_count)
        self._log_once("lost", "track states were lost in DDS before the node could take them")

    def _on_map(self, msg: String) -> None:
        """Hand a map message to the builder (it returns at once; a newer map supersedes)."""
        self.counters.maps_received += 1
        self.map_builder.submit(msg.data, source=self.sub_map.topic_name)

    def _on_map_built(self, outcome: MapBuildOutcome) -> None:
        """Log and count how one map submission ended (on the builder's thread)."""
        kept = self.service.map_state
        refused, text = self.counters.map_outcome(outcome, kept.map_id if kept else None)
        if refused and outcome.error is not None:
            self._log_once(f"map:{outcome.error.cause}", text)
        elif text:
            self._log().info(text)

    def _waiting_states(self) -> Iterator[Odometry]:
        return waiting_messages(self.sub_track, self.settings.input_depth, self._take_failed)

    def _take_failed(self, exc: Exception) -> None:
        self._log_once("take_pending", f"could not take waiting track states: {exc!r}")

    def _answer(self, msg: Odometry, t_received: float) -> None:
        """Answer one state and publish it (the answer loop's publish; the lock held)."""
        subs = self.outputs.subscribers()
        cloud = subs[topics.OUTPUT_CLOUD] > 0  # the kernel writes the cloud's points in its pass
        xy = self.outputs.needs_xy(subs)  # the selection alone: the kept ids only
        result = self.service.answer(track_query(msg), cloud=cloud, xy=xy)
        if not result.valid:
            self.counters.reject(cause := result.reason or REJECT_INTERNAL)
            self._log_once(cause, not_answered(result))
        self.outputs.publish(result, msg.header.stamp, subs, t_received)

    def publish_diagnostics(self) -> None:
        """Publish one ``DiagnosticArray`` on ``/diagnostics`` (nothing once released)."""
        outputs, pub = self.__dict__.get("outputs"), self.__dict__.get("pub_diag")
        if self._up and outputs is not None and pub is not None:  # not a timer racing a release
            subs = outputs.subscribers()
            pub.publish(self.counters.array(self, self.service, self.inbox.counts, subs))
