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
about once per second. The work itself is :class:`trajset_ros.serve.anchor_service.AnchorService`.

Run: ``trajset_node --ros-args --params-file config/trajset_node.yaml -p manifest_path:=DIR``
(or ``python -m trajset_ros.node``; the entry point is :mod:`trajset_ros.node`). See docs/node.md.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import orjson
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import (
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import (
    ColorRGBA,
    Float32MultiArray,
    Header,
    String,
    UInt32MultiArray,
)
from visualization_msgs.msg import MarkerArray

from trajset_ros.classify.settings import (
    DFS_ROOTS,
    TAG_RULES,
    ClassifierSettings,
    ClassifierSettingsError,
)
from trajset_ros.core.constants import (
    NUM_FUTURE_STEPS,
    SCENE_INTERSECTION,
    SCENE_NON_INTERSECTION,
    SCENE_TYPES,
)
from trajset_ros.core.errors import TrajsetError
from trajset_ros.ros.anchor_msgs import (
    MARKER_NS_PREFIX,
    MarkerArrayEncoder,
    anchor_ids_msg,
    anchor_messages,
    line_list_points,
)
from trajset_ros.serve.anchor_service import (
    MAP_REJECT_CAUSES,
    MAX_KERNEL_THREADS,
    OUTPUT_FRAMES,
    REJECT_CAUSES,
    AnchorResult,
    AnchorService,
    MapRejectedError,
    ServiceSettings,
    TrackQuery,
    yaw_from_orientation,
)
from trajset_ros.sets.artifacts import ArtifactError

NODE_NAME: Final[str] = "trajset_node"
TOPIC_MAP: Final[str] = "~/input/vector_map"
TOPIC_TRACK: Final[str] = "~/input/focal_track"
TOPIC_ANCHORS: Final[str] = "~/output/anchors"
TOPIC_CLOUD: Final[str] = "~/output/anchor_cloud"
TOPIC_IDS: Final[str] = "~/output/anchor_ids"
TOPIC_SCENE: Final[str] = "~/output/scene"
TOPIC_MARKERS: Final[str] = "~/output/markers"
TOPIC_DIAGNOSTICS: Final[str] = "/diagnostics"
REJECT_INTERNAL: Final[str] = "internal_error"
SCENE_COLORS: Final[dict[str, tuple[float, float, float, float]]] = {
    SCENE_INTERSECTION: (1.0, 0.55, 0.0, 0.6),
    SCENE_NON_INTERSECTION: (0.1, 0.75, 0.3, 0.6),
}
UNKNOWN_COLOR: Final[tuple[float, float, float, float]] = (0.6, 0.6, 0.6, 0.6)

# The latched map: a late-joining node still receives the last map published.
MAP_QOS: Final[QoSProfile] = QoSProfile(  # type: ignore[no-untyped-call]
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


class ParameterError(TrajsetError):
    """A parameter value the node refuses; the message names the parameter."""


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter: default, descriptor text and a validity check."""

    name: str
    default: Any
    description: str
    check: Callable[[Any], str | None] | None = None  # returns a complaint or None
    float_range: tuple[float, float] | None = None
    int_range: tuple[int, int] | None = None


def _positive(v: Any) -> str | None:
    return None if math.isfinite(v) and v > 0 else "must be a finite number > 0"


def _one_of(choices: Sequence[str]) -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        return None if v in choices else f"must be one of {list(choices)}"

    return check


def _non_empty(v: Any) -> str | None:
    return None if str(v).strip() else "must not be empty"


def _heading(v: Any) -> str | None:
    return None if math.isfinite(v) and 0.0 < v <= 180.0 else "must be in (0, 180] degrees"


def _resolution(v: Any) -> str | None:
    return None if math.isfinite(v) and 0.0 < v <= 5.0 else "must be in (0, 5] m"


def _between(lo: int, hi: int) -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        return None if lo <= v <= hi else f"must be in [{lo}, {hi}]"

    return check


def _goal_distance(v: Any) -> str | None:
    return None if not math.isnan(v) else "must be a number (< 0: unbounded)"


PARAMS: Final[tuple[ParamSpec, ...]] = (
    ParamSpec("manifest_path", "", "manifest.json of a set folder, or the folder", _non_empty),
    ParamSpec("map_frame", "map", "frame id the focal-track poses must carry", _non_empty),
    ParamSpec(
        "classifier.search_radius_m",
        5.0,
        "candidate lanes: centerline within this distance of the position (m)",
        _positive,
        float_range=(0.0, 1000.0),
    ),
    ParamSpec(
        "classifier.heading_threshold_deg",
        10.0,
        "candidate lanes: local direction within this angle of the heading (deg)",
        _heading,
        float_range=(0.0, 180.0),
    ),
    ParamSpec(
        "classifier.max_goal_distance_m",
        -1.0,
        "DFS bound on travelled centerline length (m); < 0: unbounded (the paper)",
        _goal_distance,
    ),
    ParamSpec(
        "classifier.dfs_roots",
        "source",
        "DFS from the source lane only, or from every candidate (the paper's text)",
        _one_of(DFS_ROOTS),
    ),
    ParamSpec(
        "classifier.goal_horizon_s",
        -1.0,
        "speed-dependent DFS bound: speed * horizon + goal_margin_m (s); < 0: off",
        _goal_distance,
    ),
    ParamSpec(
        "classifier.goal_margin_m",
        10.0,
        "margin of the speed-dependent DFS bound (m)",
        lambda v: None if math.isfinite(v) and v >= 0 else "must be a finite number >= 0",
    ),
    ParamSpec(
        "classifier.tag_rule",
        "any",
        "tag 1 if any goal lane is an intersection lane, or if the first one is",
        _one_of(TAG_RULES),
    ),
    ParamSpec("dac.enabled", True, "prune anchors that leave the drivable area"),
    ParamSpec(
        "dac.raster_resolution_m",
        0.1,
        "cell size of the drivable-area raster (m)",
        _resolution,
        float_range=(0.0, 5.0),
    ),
    ParamSpec(
        "output_frame",
        "map",
        "map: anchors placed at the track's pose; actor: anchors in the track's frame",
        _one_of(OUTPUT_FRAMES),
    ),
    ParamSpec(
        "markers.enabled",
        True,
        "publish ~/output/markers (one LINE_LIST per answer; built only while subscribed)",
    ),
    ParamSpec(
        "markers.max_anchors",
        50,
        "cap on the anchors drawn in the markers (the set's first ones)",
        lambda v: None if v >= 1 else "must be >= 1",
        int_range=(1, 100_000),
    ),
    ParamSpec(
        "diagnostics_period_s",
        1.0,
        "period of /diagnostics (s)",
        _positive,
        float_range=(0.0, 3600.0),
    ),
    ParamSpec(
        "latency_window",
        2000,
        "number of recent answers the latency percentiles cover",
        lambda v: None if v >= 10 else "must be >= 10",
        int_range=(10, 1_000_000),
    ),
    ParamSpec(
        "input_depth",
        100,
        "queue depth of ~/input/focal_track (several tracks share it)",
        lambda v: None if v >= 1 else "must be >= 1",
        int_range=(1, 100_000),
    ),
    ParamSpec(
        "executor_threads",
        1,
        "threads of the executor main() spins (1: single-threaded, lowest latency, a new map "
        "blocks answers while it builds; >= 2: answers continue on the old map meanwhile)",
        _between(1, 16),
        int_range=(1, 16),
    ),
    ParamSpec(
        "kernel_threads",
        2,
        "threads the DAC and message-filling passes of an answer are split over "
        "(1: the callback thread alone)",
        _between(1, MAX_KERNEL_THREADS),
        int_range=(1, MAX_KERNEL_THREADS),
    ),
    ParamSpec(
        "output_depth",
        10,
        "queue depth of the output topics",
        lambda v: None if v >= 1 else "must be >= 1",
        int_range=(1, 100_000),
    ),
)

_PY_TO_PARAM_TYPE: Final[dict[type, int]] = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(
        name=spec.name,
        type=_PY_TO_PARAM_TYPE[type(spec.default)],
        description=spec.description,
        read_only=True,
    )
    if spec.float_range is not None:
        d.floating_point_range = [
            FloatingPointRange(from_value=spec.float_range[0], to_value=spec.float_range[1])
        ]
    if spec.int_range is not None:
        d.integer_range = [
            IntegerRange(from_value=spec.int_range[0], to_value=spec.int_range[1], step=1)
        ]
    return d


class LatencyWindow:
    """Ring buffer of the most recent processing latencies (seconds)."""

    def __init__(self, size: int) -> None:
        self._buf = np.zeros(size, dtype=np.float64)
        self._n = 0

    def add(self, seconds: float) -> None:
        """Record one latency."""
        self._buf[self._n % self._buf.size] = seconds
        self._n += 1

    @property
    def count(self) -> int:
        """Latencies recorded so far (all time)."""
        return self._n

    def percentiles_ms(self) -> dict[str, float]:
        """p50, p90, p99 and max of the window in milliseconds (empty when no sample)."""
        filled = self._buf[: min(self._n, self._buf.size)]
        if filled.size == 0:
            return {}
        p50, p90, p99 = np.percentile(filled, [50.0, 90.0, 99.0]) * 1e3
        return {
            "p50": float(p50),
            "p90": float(p90),
            "p99": float(p99),
            "max": float(filled.max() * 1e3),
        }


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
        self.params: dict[str, Any] = self._declare_and_validate()
        settings = self._settings()
        self.service = AnchorService.from_manifest(self.params["manifest_path"], settings)
        self.markers_enabled = bool(self.params["markers.enabled"])
        self.max_marker_anchors = int(self.params["markers.max_anchors"])
        self._marker_encoder = MarkerArrayEncoder()

        # Counters (read by the diagnostics timer).
        self.answered = 0
        self.markers_published = 0
        self.rejected: dict[str, int] = dict.fromkeys((*REJECT_CAUSES, REJECT_INTERNAL), 0)
        self.maps_received = 0
        self.maps_rejected: dict[str, int] = dict.fromkeys(MAP_REJECT_CAUSES, 0)
        self.latency = LatencyWindow(int(self.params["latency_window"]))
        self._logged_causes: set[str] = set()
        self._lock = threading.Lock()

        out_depth = int(self.params["output_depth"])
        self.pub_anchors = self.create_publisher(Float32MultiArray, TOPIC_ANCHORS, out_depth)
        self.pub_cloud = self.create_publisher(PointCloud2, TOPIC_CLOUD, out_depth)
        self.pub_ids = self.create_publisher(UInt32MultiArray, TOPIC_IDS, out_depth)
        self.pub_scene = self.create_publisher(String, TOPIC_SCENE, out_depth)
        self.pub_markers = self.create_publisher(MarkerArray, TOPIC_MARKERS, out_depth)
        self.pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, 10)
        # The map is built in its own callback group: with a multi-threaded executor, tracks
        # keep being answered on the old map while a new one is built, then one swap.
        self._map_group = MutuallyExclusiveCallbackGroup()  # type: ignore[no-untyped-call]
        self.sub_map = self.create_subscription(
            String, TOPIC_MAP, self._on_map, MAP_QOS, callback_group=self._map_group
        )
        track_qos = QoSProfile(  # type: ignore[no-untyped-call]
            history=HistoryPolicy.KEEP_LAST,
            depth=int(self.params["input_depth"]),
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.sub_track = self.create_subscription(Odometry, TOPIC_TRACK, self._on_track, track_qos)
        self.diag_timer = self.create_timer(
            float(self.params["diagnostics_period_s"]), self.publish_diagnostics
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

    # ----------------------------------------------------------------------------- parameters
    def _declare_and_validate(self) -> dict[str, Any]:
        values: dict[str, Any] = {}
        for spec in PARAMS:
            try:
                param = self.declare_parameter(spec.name, spec.default, _descriptor(spec))
            except Exception as exc:  # wrong type or out of the descriptor's range
                raise ParameterError(f"parameter '{spec.name}': {exc}") from exc
            value = param.value
            expected = type(spec.default)
            if expected is float and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
                raise ParameterError(
                    f"parameter '{spec.name}': expected {expected.__name__}, got {value!r}"
                )
            if spec.check is not None:
                complaint = spec.check(value)
                if complaint is not None:
                    raise ParameterError(f"parameter '{spec.name}' = {value!r}: {complaint}")
            values[spec.name] = value
        return values

    def _settings(self) -> ServiceSettings:
        p = self.params
        goal = float(p["classifier.max_goal_distance_m"])
        horizon = float(p["classifier.goal_horizon_s"])
        try:
            classifier = ClassifierSettings(
                search_radius_m=float(p["classifier.search_radius_m"]),
                heading_threshold_deg=float(p["classifier.heading_threshold_deg"]),
                max_goal_distance_m=goal if goal >= 0.0 else None,
                dfs_roots=p["classifier.dfs_roots"],
                goal_horizon_s=horizon if horizon >= 0.0 else None,
                goal_margin_m=float(p["classifier.goal_margin_m"]),
                tag_rule=p["classifier.tag_rule"],
            )
        except ClassifierSettingsError as exc:
            raise ParameterError(f"parameter classifier.{exc}") from exc
        try:
            return ServiceSettings(
                classifier=classifier,
                dac_enabled=bool(p["dac.enabled"]),
                raster_resolution_m=float(p["dac.raster_resolution_m"]),
                output_frame=str(p["output_frame"]),
                map_frame=str(p["map_frame"]),
                kernel_threads=int(p["kernel_threads"]),
            )
        except ValueError as exc:
            raise ParameterError(f"parameter {exc}") from exc

    # ----------------------------------------------------------------------------- helpers
    def _log_once(self, cause: str, text: str) -> None:
        if cause in self._logged_causes:
            return
        self._logged_causes.add(cause)
        self._log().warning(f"{text} [{cause}: logged once, counted in /diagnostics]")

    def _scene_json(self, result: AnchorResult, latency_s: float) -> String:
        scene = result.scene
        doc = {
            "track_id": result.track_id,
            "stamp": {
                "sec": result.stamp_ns // 1_000_000_000,
                "nanosec": result.stamp_ns % 1_000_000_000,
            },
            "valid": result.valid,
            "reason": result.reason,
            "scene_type": result.scene_type,
            "set_name": result.set_name,
            "k_total": result.k_total,
            "k_kept": result.k_kept,
            "dac": result.dac,
            "latency_ms": latency_s * 1e3,
            "frame_id": result.frame_id if result.valid else None,
            "map_id": result.map_id,
            "source_lane": scene.source_lane if scene is not None else None,
            "num_goal_lanes": len(scene.goal_lanes) if scene is not None else 0,
        }
        return String(data=orjson.dumps(doc).decode())

    # ----------------------------------------------------------------------------- callbacks
    def _on_map(self, msg: String) -> None:
        self.maps_received += 1
        self.wait_warm()
        try:
            state = self.service.load_map_json(msg.data, source=self.sub_map.topic_name)
        except MapRejectedError as exc:
            self.maps_rejected[exc.cause] += 1
            kept = self.service.map_state
            keep = f"keeping map {kept.map_id}" if kept is not None else "no map yet"
            self._log_once(f"map:{exc.cause}", f"map refused ({keep}): {exc}")
            return
        except Exception as exc:  # never crash on input
            self.maps_rejected["invalid_map"] += 1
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
            self.rejected[REJECT_INTERNAL] += 1
            self._log_once(REJECT_INTERNAL, f"could not answer a track state: {exc!r}")

    def _answer(self, msg: Odometry, t0: float) -> None:
        stamp = msg.header.stamp
        pose = msg.pose.pose
        q = pose.orientation
        query = TrackQuery(
            track_id=msg.child_frame_id,
            frame_id=msg.header.frame_id,
            stamp_ns=int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec),
            x=float(pose.position.x),
            y=float(pose.position.y),
            yaw=yaw_from_orientation(q.x, q.y, q.z, q.w),
            speed=math.hypot(msg.twist.twist.linear.x, msg.twist.twist.linear.y),
        )
        result = self.service.answer(query)
        if not result.valid:
            cause = result.reason or REJECT_INTERNAL
            self.rejected[cause] = self.rejected.get(cause, 0) + 1
            self._log_once(
                cause,
                f"track {query.track_id!r} (frame {query.frame_id!r}, pose "
                f"({query.x:.2f}, {query.y:.2f}, yaw {query.yaw:.3f})) not answered: {cause}",
            )
            self.pub_scene.publish(self._scene_json(result, time.perf_counter() - t0))
            return
        header = Header(stamp=stamp, frame_id=result.frame_id)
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
        if self.markers_enabled and self.pub_markers.get_subscription_count() > 0:
            kept = np.frombuffer(anchors.data, dtype=np.float32).reshape(-1, NUM_FUTURE_STEPS, 2)
            r, g, b, a = SCENE_COLORS.get(result.scene_type, UNKNOWN_COLOR)
            self.pub_markers.publish(
                self._marker_encoder.encode(
                    header,
                    MARKER_NS_PREFIX + result.track_id,
                    ColorRGBA(r=r, g=g, b=b, a=a),
                    line_list_points(kept, self.max_marker_anchors),
                )
            )
            self.markers_published += 1
        self.answered += 1
        self.pub_scene.publish(self._scene_json(result, time.perf_counter() - t0))
        self.latency.add(time.perf_counter() - t0)

    # ----------------------------------------------------------------------------- diagnostics
    def diagnostics(self) -> DiagnosticStatus:
        """The node's status: map, sets, answered and rejected counts, latency percentiles."""
        state = self.service.map_state
        values: list[tuple[str, str]] = [
            ("map_loaded", str(state is not None).lower()),
            ("map_id", state.map_id if state is not None else ""),
            ("map_lanes", str(len(state.vector_map.lanes)) if state is not None else "0"),
            ("maps_received", str(self.maps_received)),
        ]
        values += [(f"maps_rejected.{c}", str(n)) for c, n in self.maps_rejected.items()]
        values.append(("sets_loaded", str(len({s.name for s in self.service.sets.values()}))))
        values += [
            (f"set.{t}", f"{self.service.sets[t].name} (K={self.service.sets[t].size})")
            for t in SCENE_TYPES
        ]
        values.append(("answered", str(self.answered)))
        values.append(("markers_published", str(self.markers_published)))
        values.append(("rejected", str(sum(self.rejected.values()))))
        values += [(f"rejected.{c}", str(n)) for c, n in self.rejected.items()]
        pct = self.latency.percentiles_ms()
        values.append(("latency_samples", str(min(self.latency.count, self.latency._buf.size))))
        values += [(f"latency_{k}_ms", f"{v:.3f}") for k, v in pct.items()]
        if state is None:
            level, message = DiagnosticStatus.WARN, "no map yet: track states are not answered"
        elif sum(self.rejected.values()):
            level, message = DiagnosticStatus.OK, "answering (some inputs rejected)"
        else:
            level, message = DiagnosticStatus.OK, "answering"
        return DiagnosticStatus(
            level=level,
            name=f"{self.get_name()}: anchor sets",
            message=message,
            hardware_id=self.get_fully_qualified_name(),
            values=[KeyValue(key=k, value=v) for k, v in values],
        )

    def publish_diagnostics(self) -> None:
        """Publish one ``DiagnosticArray`` on ``/diagnostics``."""
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [self.diagnostics()]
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
        threads = int(node.params["executor_threads"])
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
