"""``trajset bag play``: publish bags into live topics with their recorded QoS (SPEC section 7).

Each topic gets a publisher with the recorded offered QoS (reliability, durability, history
depth; a profile recorded with unknown history gets keep-last of depth 100), so the latched map
(transient local) reaches subscribers that join late. Messages go out as recorded CDR bytes
(``Publisher.publish(bytes)``), in log-time order, paced by ``rate`` (1.0 = real time, 0 = as
fast as possible). Several bags play one after the other; ``loop`` repeats the list.

Only the selected topics are checked (a type that is not installed on a topic left out with
``topics`` does not stop the replay). Playing starts after reading the bags' summaries: the
messages are decompressed on a reader thread a bounded number ahead of the player (the next bag
is read ahead while the current one plays), never the whole bag first. With ``clock_hz`` the
player publishes ``/clock`` (``rosgraph_msgs/msg/Clock``, the bag time scaled by the rate, as
``ros2 bag play --clock``): before every message and at ``clock_hz`` while it waits, so a node
run with ``use_sim_time`` follows the bag.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from trajset_ros.bag.errors import BagError
from trajset_ros.bag.metadata import QosProfile
from trajset_ros.bag.reader import BagContents, open_bag
from trajset_ros.core.stamps import join_ns, ns_to_s, s_to_ns, split_ns
from trajset_ros.ros.bag.installed import check_playable, message_class
from trajset_ros.ros.bag.names import resolve_topic

UNKNOWN_HISTORY_DEPTH: Final[int] = 100
MIN_STREAM_DEPTH: Final[int] = 1000
"""History depth offered at least for volatile topics: a reliable writer only redelivers what is
still in its history, so a fast replay with the recorded depth (10) can overwrite messages a
subscriber has not acknowledged yet. History plays no part in QoS compatibility."""
AUTO_LATCH_DELAY_S: Final[float] = 0.5
"""The pause after a bag's latched messages when ``latch_delay`` is None (auto): they are
first acknowledged by every matched subscriber, then this long for a node to build the map
(the fixture's takes about 0.1 s), so that the first state is answered, not ``no_map``."""
LATCH_ACK_TIMEOUT_S: Final[float] = 2.0
READ_AHEAD_MESSAGES: Final[int] = 4096
"""Messages the reader thread decompresses ahead of the player (bounds the memory used)."""
CLOCK_TOPIC: Final[str] = "/clock"
CLOCK_QOS: Final[QoSProfile] = QoSProfile(  # type: ignore[no-untyped-call]
    depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
)
"""rclcpp's ClockQoS, what ``ros2 bag play --clock`` offers and a sim-time subscriber asks."""
_END: Final[object] = object()


class _ReadAhead:
    """Iterate a bag's messages that a daemon thread reads (and decompresses) ahead."""

    def __init__(self, messages: Iterator[tuple[str, int, bytes]]) -> None:
        self._queue: queue.Queue[object] = queue.Queue(maxsize=READ_AHEAD_MESSAGES)
        self._messages = messages
        self._cancel = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            for item in self._messages:
                while not self._cancel.is_set():
                    try:
                        self._queue.put(item, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if self._cancel.is_set():
                    return
            self._queue.put(_END)
        except BaseException as exc:  # handed to the player's thread
            self._queue.put(exc)

    def __iter__(self) -> Iterator[tuple[str, int, bytes]]:
        while True:
            item = self._queue.get()
            if item is _END:
                return
            if isinstance(item, BaseException):
                raise item
            yield item  # type: ignore[misc]

    def cancel(self) -> None:
        """Stop the reader thread (the player stopped early)."""
        self._cancel.set()


def to_rclpy_qos(profiles: Sequence[QosProfile]) -> QoSProfile:
    """The QoS to offer when replaying a topic recorded with ``profiles`` (as rosbag2 adapts).

    All profiles agreeing on reliability and durability -> those; otherwise reliable volatile.
    The recorded keep-last depth is kept for latched topics (depth 1: only the last map reaches a
    late subscriber) and raised to :data:`MIN_STREAM_DEPTH` for volatile ones.
    """
    if profiles and all(
        (p.reliability, p.durability) == (profiles[0].reliability, profiles[0].durability)
        for p in profiles
    ):
        p = profiles[0]
        reliability = (
            ReliabilityPolicy.BEST_EFFORT
            if p.reliability == "best_effort"
            else ReliabilityPolicy.RELIABLE
        )
        durability = DurabilityPolicy.TRANSIENT_LOCAL if p.latched else DurabilityPolicy.VOLATILE
        if p.history == "keep_all":
            return QoSProfile(  # type: ignore[no-untyped-call]
                history=HistoryPolicy.KEEP_ALL, reliability=reliability, durability=durability
            )
        depth = p.depth if p.history == "keep_last" and p.depth > 0 else UNKNOWN_HISTORY_DEPTH
        if not p.latched:
            depth = max(depth, MIN_STREAM_DEPTH)
        return QoSProfile(  # type: ignore[no-untyped-call]
            depth=depth, reliability=reliability, durability=durability
        )
    return QoSProfile(depth=MIN_STREAM_DEPTH)  # type: ignore[no-untyped-call]


@dataclass
class PlayStats:
    """What a play run did.

    Attributes:
        published: messages published per (remapped) topic.
        wall_s: wall time of the run.
        bag_s: bag time covered (sum over bags and loops).
        paused_s: wall time spent in ``latch_delay`` pauses (not counted in :attr:`speedup`).
        start_monotonic: ``time.monotonic()`` when the first message was due.
    """

    published: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    bag_s: float = 0.0
    paused_s: float = 0.0
    start_monotonic: float = 0.0

    @property
    def total(self) -> int:
        """All messages published."""
        return sum(self.published.values())

    @property
    def speedup(self) -> float:
        """Bag time over wall time (pauses excluded)."""
        busy = self.wall_s - self.paused_s
        return self.bag_s / busy if busy > 0 else float("inf")


class BagPlayer:
    """Replays bags through publishers of a node.

    Args:
        node: the node that owns the publishers (it need not spin).
        bags: ``.mcap`` files or bag folders.
        rate: playback rate factor (1.0 real time; 0 or less: no pacing).
        loop: repeat the bag list until :meth:`stop`.
        topics: only these topics (default all).
        remap: bag topic -> published topic.
        wait_for_subscribers: seconds to wait, before the first message, for every publisher of
            a volatile topic to have a matched subscription (latched topics need no wait: a late
            subscriber still gets them). 0: do not wait.
        latch_delay: seconds to pause after each bag's leading latched messages (the map), so
            that subscribers can digest them before the stream starts (0: no pause, as rosbag2;
            None: auto, the latched messages acknowledged by every matched subscriber, then
            :data:`AUTO_LATCH_DELAY_S`). ``wait_for_subscribers`` then waits for the latched
            topics' subscribers too, so the map reaches the node before the first state.
        clock_hz: publish ``/clock`` at this rate while waiting (and before every message);
            None: no clock.
        verify: read every bag once (chunk CRCs, counts) before publishing anything.

    Raises:
        BagError: a bag's summary is corrupt, a selected topic has an unknown schema or a
            different type hash, a scene bag has no map (checked for every bag before anything
            is published), or a remapped name is not a valid topic name.
    """

    def __init__(
        self,
        node: Node,
        bags: Sequence[Path | str],
        rate: float = 1.0,
        loop: bool = False,
        topics: Sequence[str] | None = None,
        remap: Mapping[str, str] | None = None,
        wait_for_subscribers: float = 0.0,
        latch_delay: float | None = 0.0,
        clock_hz: float | None = None,
        verify: bool = False,
    ) -> None:
        if not bags:
            raise BagError("bag play: no bag given")
        for name, value in (("rate", rate), ("latch_delay", latch_delay)):
            if value is None:
                continue
            if not value >= 0 or value == float("inf"):
                raise BagError(f"bag play: {name} must be a finite number >= 0, got {value}")
        if clock_hz is not None and not 0 < clock_hz < float("inf"):
            raise BagError(f"bag play: clock rate must be a finite number > 0, got {clock_hz}")
        self.node = node
        self.rate = rate
        self.loop = loop
        self.remap = dict(remap or {})
        self.wait_for_subscribers = wait_for_subscribers
        self.latch_delay = latch_delay
        self.clock_hz = clock_hz
        self.bags: list[BagContents] = [open_bag(b, verify=verify) for b in bags]
        wanted = set(topics) if topics else None
        if wanted:
            known = {t for bag in self.bags for t in bag.topics}
            missing = sorted(wanted - known)
            if missing:
                raise BagError(f"{self.bags[0].path}: no topic {missing[0]!r} in the bag(s)")
        for bag in self.bags:
            check_playable(bag, topics=wanted)
        self.topics = wanted
        self._selected = list(wanted) if wanted is not None else None
        self._publishers: dict[str, Publisher] = {}
        self._stop = threading.Event()
        self._due = time.monotonic()
        for bag in self.bags:
            for info in bag.topics.values():
                if wanted is not None and info.name not in wanted:
                    continue
                out = resolve_topic(node, self.remap.get(info.name, info.name), "--remap")
                self.remap[info.name] = out
                if out not in self._publishers:
                    cls = message_class(info.type, f"{bag.path}: topic {info.name!r}")
                    self._publishers[out] = node.create_publisher(cls, out, to_rclpy_qos(info.qos))
        self._clock: Publisher | None = None
        if clock_hz is not None:
            from rosgraph_msgs.msg import Clock  # type: ignore[import-untyped]

            self._clock = node.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
            self._clock_msg = Clock()

    @property
    def publishers(self) -> dict[str, Publisher]:
        """Published topic -> publisher."""
        return dict(self._publishers)

    def stop(self) -> None:
        """Ask a running :meth:`play` to return."""
        self._stop.set()

    def _wait_matched(self) -> None:
        deadline = time.monotonic() + self.wait_for_subscribers
        while time.monotonic() < deadline and not self._stop.is_set():
            if all(
                p.get_subscription_count() > 0
                for p in self._publishers.values()
                if self.latch_delay is None or not _latched(p)
            ):
                return
            time.sleep(0.01)

    def play(self) -> PlayStats:
        """Publish every bag once (or until :meth:`stop` with ``loop``); returns the counts.

        The schedule is continuous over the bag list: each bag starts when the previous one's
        last message was due, so per-bag work does not accumulate as lag. The wall time counts
        from the first message (after any wait for subscribers) to the last acknowledgement of
        the reliable publishers (at most 2 s).
        """
        stats = PlayStats(published=dict.fromkeys(self._publishers, 0))
        readers = [_ReadAhead(self.bags[0].messages(self._selected))]
        if self.wait_for_subscribers > 0:
            self._wait_matched()
        start_wall = time.monotonic()
        stats.start_monotonic = start_wall
        self._due = start_wall
        try:
            while True:
                for k in range(len(self.bags)):
                    if self._stop.is_set():
                        break
                    nxt = (k + 1) % len(self.bags)
                    if len(readers) == 1 and (nxt > 0 or self.loop):
                        readers.append(_ReadAhead(self.bags[nxt].messages(self._selected)))
                    self._play_bag(readers.pop(0), stats)
                if not self.loop or self._stop.is_set():
                    break
        finally:
            for reader in readers:
                reader.cancel()
        for pub in self._publishers.values():
            if pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                pub.wait_for_all_acked(Duration(seconds=2.0))
        stats.wall_s = time.monotonic() - start_wall
        return stats

    def _play_bag(self, messages: Iterable[tuple[str, int, bytes]], stats: PlayStats) -> None:
        t_first: int | None = None
        t_last = 0
        wall0 = self._due
        if self._clock is not None:  # each bag's clock starts afresh (its own time line)
            self._clock_msg.clock.sec = self._clock_msg.clock.nanosec = 0
        leading = self.latch_delay is None or self.latch_delay > 0
        latched_sent: list[Publisher] = []
        for topic, t_ns, data in messages:
            if self._stop.is_set():
                break
            out = self.remap.get(topic, topic)
            pub = self._publishers[out]
            if leading and not _latched(pub):
                leading = False
                paused = time.monotonic()
                delay = self.latch_delay
                if delay is None:  # auto: delivered first, then time to build
                    delay = AUTO_LATCH_DELAY_S if latched_sent else 0.0
                    for p in latched_sent:
                        if p.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                            p.wait_for_all_acked(Duration(seconds=LATCH_ACK_TIMEOUT_S))
                if self._stop.wait(delay):
                    break
                waited = time.monotonic() - paused
                wall0 = max(wall0, paused) + waited
                stats.paused_s += waited
            elif leading and pub not in latched_sent:
                latched_sent.append(pub)
            if t_first is None:
                t_first = t_ns
            t_last = t_ns
            if self.rate > 0:
                self._due = wall0 + ns_to_s(t_ns - t_first) / self.rate
                if self._wait_until(self._due, t_ns):
                    break
            else:
                self._due = time.monotonic()
            if self._clock is not None:
                self._publish_clock(t_ns)
            pub.publish(data)
            stats.published[out] += 1
        if t_first is not None:
            stats.bag_s += ns_to_s(t_last - t_first)

    def _wait_until(self, due: float, t_ns: int) -> bool:
        """Sleep until ``due`` (publishing /clock meanwhile); True if stopped."""
        if self._clock is None or self.clock_hz is None:
            delay = due - time.monotonic()
            return delay > 0 and self._stop.wait(delay)
        period = 1.0 / self.clock_hz
        while (left := due - time.monotonic()) > 0:
            if self._stop.wait(min(period, left)):
                return True
            now_left = max(0.0, due - time.monotonic())
            self._publish_clock(t_ns - s_to_ns(now_left * self.rate))
        return False

    def _publish_clock(self, t_ns: int) -> None:
        assert self._clock is not None
        stamp = self._clock_msg.clock
        if t_ns < join_ns(stamp.sec, stamp.nanosec):
            return  # never backwards within a bag
        stamp.sec, stamp.nanosec = split_ns(t_ns)
        self._clock.publish(self._clock_msg)


def _latched(pub: Publisher) -> bool:
    """A publisher offering transient-local durability (a late subscriber still gets it)."""
    return bool(pub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL)
