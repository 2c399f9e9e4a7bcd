"""A ROS client of ``trajset_node``: publish the map and track states, collect the outputs.

The one harness the node tests, the node benchmarks and the demo drive a node with. It
publishes the map with the map QoS and track states as ``nav_msgs/Odometry``
(:mod:`trajset_ros.ros.track_msgs`), subscribes to the outputs (and ``/diagnostics`` if asked)
and records, per output, the first arrival time of each input stamp (``anchor_selection``,
``anchor_set``, ``scene`` and ``anchor_cloud`` carry the stamp; the others are matched to the
stamp :meth:`NodeClient.request` is waiting for), and calls the ``~/get_anchor_set`` and
``~/get_anchor_selection`` services (:meth:`NodeClient.call`,
:meth:`NodeClient.call_selection`). The node builds its lazy outputs only while subscribed, so a
client subscribes to what it reads. Options serve the benchmarks: outputs taken serialized (``raw``,
as a C++ consumer or RViz would take them, no Python message object), and messages kept or
only timed (``keep``).
"""

from __future__ import annotations

import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Collection, Sequence
from typing import Any, Final

import orjson
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.publisher import Publisher
from std_msgs.msg import String

from trajset_ros.core.stamps import join_ns
from trajset_ros.ros.qos import MAP_QOS
from trajset_ros.ros.topics import (
    DIAGNOSTICS_TYPE,
    INPUT_MAP,
    INPUT_TRACK,
    NODE_NAME,
    OUTPUT_ANCHOR_SET,
    OUTPUT_CLOUD,
    OUTPUT_SCENE,
    OUTPUT_SELECTION,
    OUTPUT_TYPES,
    OUTPUTS,
    SELECTION_SERVICE_TYPE,
    SERVICE_GET_ANCHOR_SELECTION,
    SERVICE_GET_ANCHOR_SET,
    SERVICE_TYPE,
    TOPIC_DIAGNOSTICS,
    absolute,
    output_topic,
)
from trajset_ros.ros.track_msgs import odometry_msg, stamp_to_ns

DEFAULT_TARGET: Final[str] = f"/{NODE_NAME}"
DIAGNOSTICS: Final[str] = "diag"
_CDR_STAMP: Final[struct.Struct] = struct.Struct("<iI")  # a header's stamp after the CDR header


def wait_until(predicate: Callable[[], bool], timeout: float = 5.0, poll: float = 0.01) -> bool:
    """Poll ``predicate`` until it holds or ``timeout`` seconds pass; its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll)
    return predicate()


def wait_matched(publisher: Publisher, n: int = 1, timeout: float = 15.0) -> bool:
    """Wait until ``publisher`` has ``n`` matched subscriptions."""
    return wait_until(lambda: publisher.get_subscription_count() >= n, timeout, poll=0.02)


def scene_stamp_ns(doc: dict[str, Any]) -> int:
    """The input stamp of a scene document, in nanoseconds."""
    return join_ns(doc["stamp"]["sec"], doc["stamp"]["nanosec"])


class NodeClient:
    """Drives one ``trajset_node`` from ``node`` (an rclpy node the caller spins).

    Args:
        node: the client's rclpy node.
        target: the fully qualified name of the trajset node.
        outputs: the outputs to subscribe to (of :data:`~trajset_ros.ros.topics.OUTPUTS`).
        raw: outputs taken serialized (``bytes``); ``anchor_cloud``'s stamp is read from the
            CDR header.
        keep: outputs whose messages are kept in :attr:`got` (default: all subscribed); the
            others are only counted and timed. Scene documents are kept parsed (dicts).
        diagnostics: also subscribe to ``/diagnostics`` (kept in ``got["diag"]``).
        inputs: make the map and track publishers (False: a listener only, e.g. beside a
            bag player).
        depth: queue depth of the output subscriptions.
        track_depth: queue depth of the track publisher.
    """

    def __init__(
        self,
        node: Node,
        target: str = DEFAULT_TARGET,
        outputs: Collection[str] = OUTPUTS,
        *,
        raw: Collection[str] = (),
        keep: Collection[str] | None = None,
        diagnostics: bool = False,
        inputs: bool = True,
        depth: int = 50,
        track_depth: int = 100,
    ) -> None:
        self.node = node
        self.target = target
        self.lock = threading.Lock()
        self._raw = frozenset(raw)
        self._keep = frozenset(outputs if keep is None else keep) | {DIAGNOSTICS}
        self._depth = depth
        self.got: dict[str, list[Any]] = {k: [] for k in (*OUTPUTS, DIAGNOSTICS)}
        self.counts: dict[str, int] = dict.fromkeys((*OUTPUTS, DIAGNOSTICS), 0)
        self.arrived: dict[str, dict[int, float]] = {k: {} for k in OUTPUTS}
        self.sent: dict[int, float] = {}
        self._scenes: dict[tuple[str, int], dict[str, Any]] = {}
        self._awaited: int | None = None
        self._answered = threading.Event()
        # request() waits for the scene when subscribed, else the anchor set, else the selection.
        self._answer_key = next(
            (k for k in (OUTPUT_SCENE, OUTPUT_ANCHOR_SET) if k in outputs), OUTPUT_SELECTION
        )
        for key in outputs:
            self.subscribe(key)
        self.srv_client = node.create_client(SERVICE_TYPE, absolute(target, SERVICE_GET_ANCHOR_SET))
        self.srv_selection = node.create_client(
            SELECTION_SERVICE_TYPE, absolute(target, SERVICE_GET_ANCHOR_SELECTION)
        )
        if diagnostics:
            node.create_subscription(
                DIAGNOSTICS_TYPE, TOPIC_DIAGNOSTICS, self._callback(DIAGNOSTICS), depth
            )
        self.pub_map: Publisher | None = None
        self.pub_track: Publisher | None = None
        if inputs:
            self.pub_map = node.create_publisher(String, absolute(target, INPUT_MAP), MAP_QOS)
            self.pub_track = node.create_publisher(
                Odometry, absolute(target, INPUT_TRACK), track_depth
            )

    # ----------------------------------------------------------------------------- outputs
    def subscribe(self, key: str) -> None:
        """Subscribe to one more output (e.g. the markers, later)."""
        self.node.create_subscription(
            OUTPUT_TYPES[key],
            absolute(self.target, output_topic(key)),
            self._callback(key),
            self._depth,
            raw=key in self._raw,
        )

    def _stamp(self, key: str, msg: Any) -> int | None:
        if key == OUTPUT_SCENE:
            return scene_stamp_ns(msg)
        if key in (OUTPUT_CLOUD, OUTPUT_ANCHOR_SET, OUTPUT_SELECTION):
            if isinstance(msg, bytes):
                sec, nanosec = _CDR_STAMP.unpack_from(msg, 4)
                return join_ns(sec, nanosec)
            return stamp_to_ns(msg.header.stamp)
        return self._awaited

    def _callback(self, key: str) -> Callable[[Any], None]:
        is_scene = key == OUTPUT_SCENE
        answers = key == self._answer_key

        def cb(msg: Any) -> None:
            t = time.perf_counter()
            if is_scene:
                msg = orjson.loads(msg.data)
            with self.lock:
                self.counts[key] += 1
                if key in self._keep:
                    self.got[key].append(msg)
                if key == DIAGNOSTICS:
                    return
                stamp = self._stamp(key, msg)
                if stamp is not None:
                    self.arrived[key].setdefault(stamp, t)
                if is_scene and stamp is not None and key in self._keep:
                    self._scenes[(msg["track_id"], stamp)] = msg
                if answers and stamp is not None and stamp == self._awaited:
                    self._answered.set()

        return cb

    def count(self, key: str) -> int:
        """Messages received on an output (or ``diag``)."""
        with self.lock:
            return self.counts[key]

    def scenes(self) -> list[dict[str, Any]]:
        """The scene documents received so far, in arrival order."""
        with self.lock:
            return list(self.got[OUTPUT_SCENE])

    def scene(self, track_id: str, stamp_ns: int) -> dict[str, Any] | None:
        """The scene document answering one track state, if it arrived."""
        with self.lock:
            return self._scenes.get((track_id, stamp_ns))

    def scene_index(self) -> dict[tuple[str, int], dict[str, Any]]:
        """(track id, stamp) -> scene document, of the documents received so far."""
        with self.lock:
            return dict(self._scenes)

    def wait_count(self, key: str, n: int, timeout: float = 10.0) -> bool:
        """Wait until ``n`` messages of an output arrived."""
        return wait_until(lambda: self.count(key) >= n, timeout)

    def wait_scenes(self, n: int, timeout: float = 10.0) -> list[dict[str, Any]]:
        """The scene documents once ``n`` arrived.

        Raises:
            TimeoutError: fewer arrived within ``timeout``.
        """
        if not self.wait_count(OUTPUT_SCENE, n, timeout):
            raise TimeoutError(f"{self.count(OUTPUT_SCENE)} of {n} scene messages")
        return self.scenes()

    def diagnostic_values(self, timeout: float = 5.0) -> dict[str, str]:
        """The key/values of the target's status in the next ``/diagnostics`` message.

        Raises:
            TimeoutError: no new diagnostics within ``timeout``.
        """
        start = self.count(DIAGNOSTICS)
        if not wait_until(lambda: self.count(DIAGNOSTICS) > start, timeout):
            raise TimeoutError("no /diagnostics message")
        name = self.target.rsplit("/", 1)[-1]
        with self.lock:
            arr = self.got[DIAGNOSTICS][-1]
        (status,) = [s for s in arr.status if s.name.startswith(name)]
        return {kv.key: kv.value for kv in status.values}

    # ----------------------------------------------------------------------------- inputs
    def wait_connected(self, timeout: float = 10.0, settle: float = 0.2) -> bool:
        """Wait until the target takes both inputs, publishes anchor sets, offers its service."""
        pub_map, pub_track = self._inputs()
        primary = absolute(self.target, output_topic(OUTPUT_ANCHOR_SET))
        ok = wait_until(
            lambda: (
                pub_track.get_subscription_count() > 0
                and pub_map.get_subscription_count() > 0
                and self.node.count_publishers(primary) > 0
                and self.srv_client.service_is_ready()
            ),
            timeout,
        )
        time.sleep(settle)  # let the outputs' subscriptions match too
        return ok

    def _inputs(self) -> tuple[Publisher, Publisher]:
        if self.pub_map is None or self.pub_track is None:
            raise RuntimeError("this client was made without inputs")
        return self.pub_map, self.pub_track

    def send_map(self, text: str) -> None:
        """Publish a map (AV2 map JSON), latched."""
        self._inputs()[0].publish(String(data=text))

    def publish(self, msg: Odometry) -> int:
        """Publish one track state; its stamp (its send time is recorded in :attr:`sent`)."""
        stamp = stamp_to_ns(msg.header.stamp)
        pub = self._inputs()[1]
        self.sent[stamp] = time.perf_counter()
        pub.publish(msg)
        return stamp

    def send_track(
        self, track_id: str, stamp_ns: int, x: float, y: float, yaw: float, **kw: Any
    ) -> int:
        """Publish one track state (``kw``: the rest of :func:`odometry_msg`); its stamp."""
        return self.publish(odometry_msg(track_id, stamp_ns, x, y, yaw, **kw))

    def call(self, msg: Odometry, timeout: float = 5.0) -> Any:
        """Ask ``~/get_anchor_set`` for the answer to one track state (the node must be spun).

        Returns:
            The ``GetAnchorSet`` response.

        Raises:
            TimeoutError: no response within ``timeout``.
        """
        return _call(self.srv_client, SERVICE_TYPE.Request(track=msg), timeout)

    def call_selection(self, msg: Odometry, timeout: float = 5.0) -> Any:
        """Ask ``~/get_anchor_selection`` for the compact answer to one track state.

        Returns:
            The ``GetAnchorSelection`` response.

        Raises:
            TimeoutError: no response within ``timeout``.
        """
        return _call(self.srv_selection, SELECTION_SERVICE_TYPE.Request(track=msg), timeout)

    def request(self, msg: Odometry, timeout: float = 5.0) -> bool:
        """Closed loop: publish one track state, wait for its answer; False when it is missed.

        The answer awaited is the scene when subscribed, else the anchor set.
        """
        stamp = stamp_to_ns(msg.header.stamp)
        with self.lock:
            self._awaited = stamp
            self._answered.clear()
        self.publish(msg)
        return self._answered.wait(timeout)


def _call(client: Any, request: Any, timeout: float) -> Any:
    future = client.call_async(request)
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    if not done.wait(timeout):
        client.remove_pending_request(future)
        raise TimeoutError(f"no {client.srv_name} response within {timeout} s")
    return future.result()


def node_command(*params: str, args: Sequence[str] = ()) -> list[str]:
    """The command line of a ``trajset_node`` process (``python -m trajset_ros.node``).

    Args:
        *params: ``NAME:=VALUE`` parameter rules (each after a ``-p``).
        args: further ROS arguments (``-r``, ``--params-file``, ...).

    Returns:
        The argv, this interpreter first.
    """
    cmd = [sys.executable, "-m", "trajset_ros.node", "--ros-args", *args]
    for rule in params:
        cmd += ["-p", rule]
    return cmd


def stop_process(proc: subprocess.Popen[Any], timeout: float = 10.0) -> None:
    """Terminate a child process, kill it when it does not end within ``timeout``."""
    proc.terminate()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
