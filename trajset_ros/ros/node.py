"""``trajset_node``: scene-specific anchor sets for focal tracks, online (SPEC section 6).

Subscribes to the AV2 vector map (``~/input/vector_map``, ``std_msgs/String``, latched) and to
focal-track states (``~/input/focal_track``, ``nav_msgs/Odometry``; several tracks may share the
topic, ``child_frame_id`` names the track). Each state enters the input queue
(:mod:`trajset_ros.serve.track_queue`: the latest state per track wins, drops counted); when no
answer is in progress the subscription callback answers it at once (the direct path), otherwise
the answering thread takes the waiting states in turn. An answer: the scene is classified on the
cached lane graph (Algorithm 1), the set served for the scene type is placed at the track's pose
and pruned for driving-area compliance, and the outputs are published
(:mod:`trajset_ros.ros.outputs`), each only while it has a subscriber:
``~/output/anchor_selection`` (``trajset_msgs/AnchorSelection``, compact; ``valid`` false and
the reason for a rejected input), ``~/output/anchor_set``, ``~/output/anchor_ids``,
``~/output/anchors``, ``~/output/anchor_cloud``, ``~/output/markers`` and ``~/output/scene``.
The served sets are on the latched ``~/output/sets``. The services ``~/get_anchor_set`` and
``~/get_anchor_selection`` give the same answer on request. DDS's lost track states are
counted (the subscription's message-lost event). ``/diagnostics`` comes about once a second.

This is the rclpy shell: parameters are declared up front (:mod:`trajset_ros.ros.params`), the
callbacks convert messages and call :class:`trajset_ros.serve.anchor_service.AnchorService`.
Run: ``trajset_node --ros-args --params-file config/trajset_node.yaml -p manifest_path:=DIR``
(or ``python -m trajset_ros.node``; the entry point is :mod:`trajset_ros.node`). See docs/node.md.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Final

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy._rclpy_pybind11 import RCLError
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import NameValidationException
from rclpy.executors import (
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from std_msgs.msg import ColorRGBA, Header, String

from trajset_ros.core.constants import SCENE_TYPES
from trajset_ros.core.errors import TrajsetError
from trajset_ros.ros.anchor_msgs import line_list_points
from trajset_ros.ros.diagnostics import (
    REJECT_INACTIVE,
    REJECT_INTERNAL,
    LatencyWindow,
    NodeCounters,
)
from trajset_ros.ros.live_params import LiveParameters
from trajset_ros.ros.outputs import AnswerOutputs
from trajset_ros.ros.params import ParameterError, declare_parameters, node_settings
from trajset_ros.ros.qos import MAP_QOS, own_copy, subscription_overrides, track_qos
from trajset_ros.ros.services import (
    AnswerService,
    fill_anchor_set,
    fill_selection,
    refuse_anchor_set,
    refuse_selection,
)
from trajset_ros.ros.topics import (
    DIAGNOSTICS_TYPE,
    INPUT_MAP,
    INPUT_TRACK,
    NODE_NAME,
    OUTPUT_CLOUD,
    SELECTION_SERVICE_TYPE,
    SERVICE_GET_ANCHOR_SELECTION,
    SERVICE_GET_ANCHOR_SET,
    SERVICE_TYPE,
    TOPIC_DIAGNOSTICS,
    private,
)
from trajset_ros.ros.track_msgs import track_query
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.live import LiveService
from trajset_ros.serve.map_builder import MapBuilder, MapBuildOutcome
from trajset_ros.serve.query import track_id_problem
from trajset_ros.serve.result import AnchorResult
from trajset_ros.serve.track_queue import LatestPerTrack
from trajset_ros.sets.artifacts import ArtifactError

DIAGNOSTICS_DEPTH: Final[int] = 10
_BAD_ID_KEY: Final[str] = "\x00refused track id"  # no valid id contains NUL
# What loading a malformed manifest may raise besides ArtifactError (refused at start, exit 2).
_MANIFEST_ERRORS: Final[tuple[type[BaseException], ...]] = (
    OSError,
    ValueError,
    KeyError,
    TypeError,
    RecursionError,
    MemoryError,
)


def load_service(settings: Any) -> AnchorService:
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

    active: bool = True
    """Whether track states are answered (the lifecycle node: only while active)."""
    _up: bool = False

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        t_start = time.perf_counter()
        super().__init__(node_name, **kwargs)
        # One answer at a time: the answering thread and the services share the service.
        self._answer_lock = threading.Lock()
        try:
            self.params: dict[str, Any] = declare_parameters(self)
            self._bring_up(t_start)
        except BaseException:
            # A refused start destroys its rcl node here, not in a garbage collection later.
            Node.destroy_node(self)  # type: ignore[no-untyped-call]
            raise

    def _bring_up(self, t_start: float) -> None:
        """Settings, sets, endpoints and threads from the parameter values (``self.params``).

        Raises:
            ParameterError: a parameter value (or a QoS override) is refused.
            ArtifactError: the manifest or one of its served sets cannot be loaded.
        """
        self.settings = node_settings(self.params)
        self.service = load_service(self.settings)
        self.counters = NodeCounters(LatencyWindow(self.settings.latency_window))
        try:
            self._create_endpoints()
        except BaseException:
            self._destroy_endpoints()
            self.service.close()
            raise
        self._logged_causes: set[str] = set()
        self.outputs.publish_sets(
            self.service.sets, self.settings.manifest_path, self.get_clock().now().to_msg()
        )
        self.inbox: LatestPerTrack[tuple[Odometry, float]] = LatestPerTrack(
            max_tracks=self.settings.input_depth
        )
        # Maps are parsed and built on the builder's thread while the map in force answers;
        # live settings and manifests are swapped in between answers (serve.live).
        self.live = LiveService(self.service, self._answer_lock)
        self.map_builder = MapBuilder(self.live, on_done=self._on_map_built)
        self.live_params = LiveParameters(self)
        self.diag_timer = self.create_timer(
            self.settings.diagnostics_period_s, self.publish_diagnostics
        )
        self._worker = threading.Thread(target=self._work, name="trajset_answer", daemon=True)
        self._worker.start()
        self.startup_seconds = time.perf_counter() - t_start
        # Ready: sets loaded. The compiled kernels (numba cache) load in the background while
        # the node waits for its map; the first map callback waits for them.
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
            # The map is built in its own callback group: with a multi-threaded executor, the
            # subscriptions keep being served while a new one is built, then one swap.
            self._map_group = MutuallyExclusiveCallbackGroup()  # type: ignore[no-untyped-call]
            self.sub_map = self.create_subscription(
                String,
                private(INPUT_MAP),
                self._on_map,
                own_copy(MAP_QOS),
                callback_group=self._map_group,
                qos_overriding_options=subscription_overrides(),
            )
            self.sub_track = self.create_subscription(
                Odometry,
                private(INPUT_TRACK),
                self._on_track,
                track_qos(self.settings.input_depth),
                qos_overriding_options=subscription_overrides(),
                event_callbacks=SubscriptionEventCallbacks(message_lost=self._on_lost),
            )
        except (TrajsetError, RCLError, NameValidationException):
            raise
        except Exception as exc:  # rclpy refusing a qos_overrides.* value
            raise ParameterError(f"qos_overrides (a params file entry): {exc}") from exc
        self.pub_diag = self.create_publisher(
            DIAGNOSTICS_TYPE, TOPIC_DIAGNOSTICS, DIAGNOSTICS_DEPTH
        )
        lock = self._answer_lock
        self.srv = self.create_service(
            SERVICE_TYPE,
            private(SERVICE_GET_ANCHOR_SET),
            AnswerService(self, lock, fill_anchor_set, refuse_anchor_set),
        )
        self.srv_selection = self.create_service(
            SELECTION_SERVICE_TYPE,
            private(SERVICE_GET_ANCHOR_SELECTION),
            AnswerService(self, lock, fill_selection, refuse_selection, xy=False),
        )

    def _warm_up(self, t_start: float) -> None:
        try:
            self.service.warm_up()
            local = self.service.sets[SCENE_TYPES[0]].trajectories[:1]
            self.outputs.marker_encoder.encode(
                Header(), "", ColorRGBA(), line_list_points(local, 1)
            )
        except Exception as exc:  # a failed warm-up only costs the first answer time
            self._log().warning(f"kernel warm-up failed: {exc!r}")
        self.warm_seconds = time.perf_counter() - t_start

    def _release(self) -> None:
        """Stop the answering, map and kernel helper threads; destroy the endpoints."""
        if not self._up:
            return
        self._up = False
        self.remove_on_set_parameters_callback(self.live_params.on_set)
        self.inbox.close()
        self._worker.join(timeout=5.0)
        self.map_builder.close(timeout=5.0)
        self.live_params.wait_loaded(timeout=5.0)
        self.service.close()
        self._destroy_endpoints()

    def _destroy_endpoints(self) -> None:
        """Destroy what :meth:`_create_endpoints` made (so far), through the node's methods."""
        destroy: dict[str, Callable[[Any], Any]] = {
            "diag_timer": self.destroy_timer,  # first: its callback publishes on pub_diag
            "sub_track": self.destroy_subscription,
            "sub_map": self.destroy_subscription,
            "srv": self.destroy_service,
            "srv_selection": self.destroy_service,
            "pub_diag": self.destroy_publisher,
        }
        for name, how in destroy.items():
            entity = self.__dict__.pop(name, None)
            if entity is not None:
                how(entity)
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
        if cause in self._logged_causes:
            return
        self._logged_causes.add(cause)
        self._log().warning(f"{text} [{cause}: logged once, counted in /diagnostics]")

    def subscribers(self) -> dict[str, int]:
        """Subscriptions per output now (the lazy outputs are built while > 0)."""
        return self.outputs.subscribers()

    @property
    def pubs(self) -> dict[str, Any]:
        """The per-answer output publishers (``AnswerOutputs.pubs``)."""
        return self.outputs.pubs

    def _on_lost(self, info: Any) -> None:
        """The track subscription's message-lost event: DDS lost states before we saw them."""
        self.counters.lost = int(info.total_count)
        self._log_once("lost", "track states were lost in DDS before the node could take them")

    # ----------------------------------------------------------------------------- callbacks
    def _on_map(self, msg: String) -> None:
        """Hand a map message to the builder (it returns at once; a newer map supersedes)."""
        self.counters.maps_received += 1
        self.map_builder.submit(msg.data, source=self.sub_map.topic_name)

    def _on_map_built(self, outcome: MapBuildOutcome) -> None:
        """Log and count how one map submission ended (on the builder's thread)."""
        if outcome.error is not None:
            exc = outcome.error
            self.counters.maps_rejected[exc.cause] += 1
            self.counters.last_map_rejected = exc.cause
            kept = self.service.map_state
            keep = f"keeping map {kept.map_id}" if kept is not None else "no map yet"
            self._log_once(f"map:{exc.cause}", f"map refused ({keep}): {exc}")
        elif outcome.state is not None:
            self.counters.last_map_rejected = None
            state = outcome.state
            vm = state.vector_map
            self._log().info(
                f"map {state.map_id}: {len(vm.lanes)} lanes, {len(vm.drivable_areas)} drivable "
                f"areas, built in {state.build_seconds * 1e3:.0f} ms"
            )

    def _on_track(self, msg: Odometry) -> None:
        """Answer one track state here when nobody is answering, else queue it for the worker.

        Every state first enters the inbox (the latest per track wins; a dropped one is
        counted), with the states already waiting in the subscription, so a burst is never left
        to the DDS reader queue. When no answer is in progress the oldest waiting state is
        answered on this thread at once (the direct path: no hand-off to another thread); the
        answering thread takes whatever is left.
        """
        self._queue(msg, time.perf_counter())
        self._take_pending()
        if not self._answer_lock.acquire(blocking=False):
            self.inbox.notify()  # the worker or the service is answering: the worker takes it
            return
        try:
            item = self.inbox.get(0)
            if item is not None:
                self.counters.answered_direct += 1
                self._answer_safely(*item[1])
        finally:
            self._answer_lock.release()
        if len(self.inbox):
            self.inbox.notify()

    def _queue(self, msg: Odometry, t_received: float) -> None:
        # A refused track id (answered as rejected) waits under one shared key, so a hostile
        # id never takes more than one place in the queue.
        key = msg.child_frame_id if track_id_problem(msg.child_frame_id) is None else _BAD_ID_KEY
        if self.inbox.put(key, (msg, t_received), notify=False):
            self._log_once(
                "dropped:superseded",
                f"a waiting state of track {msg.child_frame_id!r} was superseded (the node is "
                "busy; the latest state per track wins; counted in /diagnostics)",
            )

    def _take_pending(self) -> None:
        """Move the states waiting in the subscription (received, not yet called back) in."""
        sub = self.sub_track
        for _ in range(self.settings.input_depth):
            try:
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
            except Exception as exc:  # e.g. the subscription destroyed while shutting down
                self._log_once("take_pending", f"could not take waiting track states: {exc!r}")
                return
            if taken is None:
                return
            self._queue(taken[0], time.perf_counter())

    def _work(self) -> None:
        """The answering thread: the states the direct path left (bursts, a busy node)."""
        # The state is taken under the answer lock, as on the direct path: answers go out in
        # the order states are taken, never an older state of a track after a newer one.
        while self.inbox.wait():  # False: closed and empty
            with self._answer_lock:
                item = self.inbox.get(0)  # None: the direct path took it meanwhile
                if item is not None:
                    self.counters.answered_queued += 1
                    self._answer_safely(*item[1])

    def _answer_safely(self, msg: Odometry, t_received: float) -> None:
        """Answer one state (the answer lock held); never raises, nothing presented as valid."""
        try:
            self._answer(msg, t_received)
        except Exception as exc:  # never crash on input; nothing presented as valid
            self.counters.reject(REJECT_INTERNAL)
            self._log_once(REJECT_INTERNAL, f"could not answer a track state: {exc!r}")

    def _rejected(self, result: AnchorResult) -> None:
        cause = result.reason or REJECT_INTERNAL
        self.counters.reject(cause)
        self._log_once(
            cause,
            f"track {result.track_id[:80]!r} (pose {result.pose[0]:.2f}, {result.pose[1]:.2f}, "
            f"yaw {result.pose[2]:.3f}) not answered: {cause}",
        )

    def _answer(self, msg: Odometry, t0: float) -> None:
        if not self.active:  # the lifecycle node, configured but not active: counted only
            self.counters.reject(REJECT_INACTIVE)
            return
        subs = self.subscribers()
        cloud = subs[OUTPUT_CLOUD] > 0  # the kernel writes the cloud's points in its pass
        xy = self.outputs.needs_xy(subs)  # the selection alone: the kept ids only
        result = self.service.answer(track_query(msg), cloud=cloud, xy=xy)
        if not result.valid:
            self._rejected(result)
        self.outputs.publish(result, msg.header.stamp, subs, t0)

    # ----------------------------------------------------------------------------- diagnostics
    def publish_diagnostics(self) -> None:
        """Publish one ``DiagnosticArray`` on ``/diagnostics`` (nothing once released)."""
        outputs, pub = self.__dict__.get("outputs"), self.__dict__.get("pub_diag")
        if not self._up or outputs is None or pub is None:  # a timer call racing a release
            return
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [
            self.counters.status(
                self.service,
                f"{self.get_name()}: anchor sets",
                self.get_fully_qualified_name(),
                dropped=self.inbox.counts,
                subscribers=outputs.subscribers(),
            )
        ]
        pub.publish(arr)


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
