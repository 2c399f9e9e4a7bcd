"""``trajset bag record``: live topics into one rosbag2-layout MCAP file (SPEC section 7).

Like ``ros2 bag record``: each topic's type is discovered from the graph, its publishers' offered
QoS are recorded in the channel metadata, and the subscription asks for reliable / transient
local only when every publisher offers it (rosbag2's ``adapt_request_to_offers``), so it matches
every publisher and still gets latched messages. Messages are stored as received CDR bytes
(raw subscriptions), log time = receive time, publish time = the sender's source timestamp.
Topics not yet in the graph are looked for again every 100 ms. The file is written under a
temporary name as it goes (:mod:`trajset_ros.bag.flushing`: a valid MCAP after every flush,
at most ``flush_interval_s`` apart), so a killed recorder loses only its last interval; it is
renamed into place by :meth:`BagRecorder.stop`; a finished recording whose rename fails is kept
under a visible name (:attr:`BagRecorder.kept`), never deleted. With ``use_sim_time`` the log
time is the node's ROS clock (``/clock``) at reception, as ``ros2 bag record --use-sim-time``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

from trajset_ros.bag.errors import BagError
from trajset_ros.bag.flushing import DEFAULT_FLUSH_INTERVAL_S
from trajset_ros.bag.metadata import INFINITE_NSEC, INFINITE_SEC, QosProfile, TopicSpec
from trajset_ros.bag.msg_defs import normalize_type_name
from trajset_ros.bag.writer import BagWriter
from trajset_ros.core.stamps import split_ns
from trajset_ros.ros.bag.installed import message_class
from trajset_ros.ros.bag.names import resolve_topic

RECORD_DEPTH: Final[int] = 1000
"""History depth the recorder's subscriptions ask for."""


def _time(d: Any) -> tuple[int, int]:
    ns = int(d.nanoseconds)
    if ns <= 0 or ns >= 2**63 - 1:
        return (INFINITE_SEC, INFINITE_NSEC) if ns != 0 else (0, 0)
    return split_ns(ns)


def offered_profile(qos: QoSProfile) -> QosProfile:
    """An endpoint's QoS as rosbag2 records it (policy names as in metadata version 9)."""

    def name(policy: Any) -> str:
        return str(policy.name).lower()

    return QosProfile(
        history=name(qos.history),
        depth=int(qos.depth),
        reliability=name(qos.reliability),
        durability=name(qos.durability),
        deadline=_time(qos.deadline),
        lifespan=_time(qos.lifespan),
        liveliness=name(qos.liveliness),
        liveliness_lease_duration=_time(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


class BagRecorder:
    """Record topics of the graph into ``out`` while the node spins.

    Args:
        node: the node that owns the subscriptions (it must spin in an executor).
        topics: topic names to record.
        out: destination ``.mcap`` file (or bag folder with ``bag_dir``).
        compression: chunk compression.
        bag_dir: write a rosbag2 bag folder (written at the end, not as it goes).
        flush_interval_s: longest time a received message stays in memory only.
        use_sim_time: stamp log times with the node's ROS clock (it must have
            ``use_sim_time`` set; ``/clock`` drives it) instead of the reception time.
    """

    def __init__(
        self,
        node: Node,
        topics: Sequence[str],
        out: Path | str,
        compression: str = "zstd",
        bag_dir: bool = False,
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
        use_sim_time: bool = False,
    ) -> None:
        if not topics:
            raise BagError("bag record: no topic given")
        self.node = node
        self.use_sim_time = use_sim_time
        self.wanted = [resolve_topic(node, t, "topic") for t in topics]
        self.writer = BagWriter(
            out,
            compression=compression,
            bag_dir=bag_dir,
            keep_finished=True,
            flush_interval_s=flush_interval_s,
        )
        self._lock = threading.Lock()
        self._subs: dict[str, Subscription] = {}
        self._counts: dict[str, int] = {}
        self.errors: dict[str, str] = {}
        """Topics that cannot be recorded (type not installed), with the reason."""
        self._closed = False
        self.flush_error: OSError | None = None
        """Why the file stopped growing (a full disk), if it did; the recording stops."""
        self._discover()
        self._timer = node.create_timer(0.1, self._tick)

    @property
    def counts(self) -> dict[str, int]:
        """Messages recorded per topic so far."""
        with self._lock:
            return dict(self._counts)

    @property
    def missing(self) -> list[str]:
        """Requested topics not (yet) in the graph."""
        return [t for t in self.wanted if t not in self._subs and t not in self.errors]

    def _tick(self) -> None:
        self._discover()
        with self._lock:
            if self._closed or self.flush_error is not None:
                return
            try:
                self.writer.flush_if_due()
            except OSError as exc:  # never raise in a timer callback: stop and report
                self.flush_error = exc

    def _discover(self) -> None:
        if self._closed or not self.missing:
            return
        graph = dict(self.node.get_topic_names_and_types())
        for topic in self.missing:
            types = graph.get(topic)
            if not types:
                continue
            try:
                type_name = normalize_type_name(types[0])
                cls = message_class(type_name, f"topic {topic!r}")
            except ValueError as exc:  # never raise in a timer callback: report and skip
                self.errors[topic] = str(exc)
                self.node.get_logger().error(  # type: ignore[no-untyped-call]
                    f"bag record: not recording: {exc}"
                )
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            offered = tuple(offered_profile(i.qos_profile) for i in infos)
            reliable = all(q.reliability == "reliable" for q in offered)
            latched = all(q.latched for q in offered)
            request = QoSProfile(  # type: ignore[no-untyped-call]
                depth=RECORD_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE
                if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if latched
                else DurabilityPolicy.VOLATILE,
            )
            with self._lock:
                self.writer.add_topic(TopicSpec(topic, type_name, offered))
                self._counts[topic] = 0
            self._subs[topic] = self.node.create_subscription(
                cls, topic, self._make_callback(topic), request, raw=True
            )

    def _make_callback(self, topic: str) -> Any:
        def callback(data: bytes, info: Any) -> None:
            recv = _info_time(info, "received_timestamp")
            src = _info_time(info, "source_timestamp")
            if self.use_sim_time:
                recv = src = int(self.node.get_clock().now().nanoseconds)
            with self._lock:
                if self._closed or self.flush_error is not None:
                    return
                try:
                    self.writer.write(topic, recv, data, src or recv)
                except OSError as exc:
                    self.flush_error = exc
                    return
                self._counts[topic] += 1

        return callback

    def wait_for_topics(self, timeout: float) -> bool:
        """Block until every requested topic is subscribed (the node must spin elsewhere)."""
        deadline = time.monotonic() + timeout
        while self.missing and time.monotonic() < deadline:
            time.sleep(0.02)
        return not self.missing

    def stop(self) -> Path:
        """Stop recording, finish the file and move it into place; returns its path."""
        with self._lock:
            if self._closed:
                return self.writer.path
            self._closed = True
        self.node.destroy_timer(self._timer)
        for sub in self._subs.values():
            self.node.destroy_subscription(sub)
        return self.writer.close()

    @property
    def kept(self) -> Path | None:
        """Where the finished recording was kept when its final rename failed (else None)."""
        return self.writer.kept

    def keep_partial(self) -> Path | None:
        """Stop, and keep what was flushed under a visible name (see ``BagWriter``)."""
        with self._lock:
            self._closed = True
        return self.writer.keep_partial()

    def abort(self) -> None:
        """Stop and leave no unfinished file behind (a finished, kept one stays)."""
        with self._lock:
            self._closed = True
        self.writer.abort()


def _info_time(info: Any, key: str) -> int:
    value = info.get(key) if isinstance(info, dict) else getattr(info, key, None)
    if value:
        return int(value)
    return time.time_ns()
