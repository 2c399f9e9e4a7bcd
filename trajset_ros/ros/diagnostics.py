"""What the node reports on ``/diagnostics``: its counters, latency window and status content.

:class:`NodeCounters` is updated by the node's callbacks; :meth:`NodeCounters.status` is the
one ``DiagnosticStatus`` the node publishes (key/values listed in docs/node.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Final

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Header

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.errors import ArgumentError
from trajset_ros.core.summary import latency_summary_ms
from trajset_ros.dac.modes import DAC_MODES
from trajset_ros.ros.topics import LAZY_OUTPUTS, OUTPUTS
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.answer_loop import AnswerCounts
from trajset_ros.serve.causes import MAP_REJECT_CAUSES
from trajset_ros.serve.map_builder import MapBuildOutcome
from trajset_ros.serve.track_queue import TrackQueueCounts

DIAGNOSTICS_DEPTH: Final[int] = 10
"""History depth of the node's ``/diagnostics`` publisher."""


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

    @property
    def filled(self) -> int:
        """Latencies the window holds now (at most its size)."""
        return min(self._n, self._buf.size)

    def since(self, count: int) -> NDArrayFloat64:
        """(N,) the latencies recorded since :attr:`count` was ``count``, oldest first.

        Raises:
            ValueError: some of them have already left the window.
        """
        n = self._n - count
        if n < 0 or n > self._buf.size:
            raise ArgumentError("count", f"{n} latencies asked, the window holds {self._buf.size}")
        idx = np.arange(count, self._n) % self._buf.size
        return self._buf[idx].copy()

    def percentiles_ms(self) -> dict[str, float]:
        """p50, p90, p99 and max of the window in milliseconds (empty when no sample)."""
        return latency_summary_ms(self._buf[: self.filled])


def _zeros(causes: tuple[str, ...]) -> dict[str, int]:
    return dict.fromkeys(causes, 0)


@dataclass(kw_only=True)
class NodeCounters(AnswerCounts):
    """The node's counts since start (written by its callbacks, read by the diagnostics timer).

    The answer loop's own counts (``answered_direct``, ``answered_queued``, ``rejected``) are
    :class:`~trajset_ros.serve.answer_loop.AnswerCounts`'.

    Attributes:
        latency: processing latencies of the recent answers (receipt to last publish).
        answered: track states answered with anchors.
        markers_published: marker messages published.
        published: messages published per output.
        service_requests: ``~/get_anchor_set`` requests answered.
        service_rejected: of those, the rejected inputs (``valid`` False).
        maps_received: map messages received.
        maps_rejected: refused map messages per cause.
        last_map_rejected: the cause of the last map submission when it was refused (None
            when the last one was installed, or none came yet): the status is WARN (a map still
            in force) or ERROR (none) until a good map is installed.
        dac_modes: valid answers per ``dac_mode`` (``trajset_ros.dac.modes.DAC_MODES``).
        lost: track states DDS reported lost before the node saw them (the subscription's
            message-lost event, ``total_count``).
        sets_published: ``~/output/sets`` messages published (one per manifest in force).
        manifests_loaded: manifests put in force at runtime (``manifest_path`` set live).
        manifests_rejected: of those, the ones whose sets could not be loaded (sets kept).
    """

    latency: LatencyWindow
    answered: int = 0
    markers_published: int = 0
    published: dict[str, int] = field(default_factory=lambda: _zeros(OUTPUTS))
    service_requests: int = 0
    service_rejected: int = 0
    maps_received: int = 0
    maps_rejected: dict[str, int] = field(default_factory=lambda: _zeros(MAP_REJECT_CAUSES))
    last_map_rejected: str | None = None
    dac_modes: dict[str, int] = field(default_factory=lambda: _zeros(DAC_MODES))
    lost: int = 0
    sets_published: int = 0
    manifests_loaded: int = 0
    manifests_rejected: int = 0

    def map_outcome(self, outcome: MapBuildOutcome, kept: str | None) -> tuple[bool, str]:
        """Count how one map submission ended; (refused, the line to log).

        Args:
            outcome: the builder's outcome.
            kept: the id of the map in force (None: no map yet).
        """
        if outcome.error is not None:
            cause = outcome.error.cause
            self.maps_rejected[cause] += 1
            self.last_map_rejected = cause
            keep = f"keeping map {kept}" if kept is not None else "no map yet"
            return True, f"map refused ({keep}): {outcome.error}"
        state = outcome.state
        if state is None:  # superseded: nothing changed
            return False, ""
        self.last_map_rejected = None
        vm = state.vector_map
        return False, (
            f"map {state.map_id}: {len(vm.lanes)} lanes, {len(vm.drivable_areas)} drivable "
            f"areas, built in {state.build_seconds * 1e3:.0f} ms"
        )

    def answered_mode(self, mode: str) -> None:
        """Count one valid answer under its ``dac_mode``."""
        self.dac_modes[mode] = self.dac_modes.get(mode, 0) + 1

    def array(
        self,
        node: Node,
        service: AnchorService,
        dropped: TrackQueueCounts,
        subscribers: Mapping[str, int],
    ) -> DiagnosticArray:
        """The ``/diagnostics`` message of ``node``: its one :meth:`status`, stamped now."""
        status = self.status(
            service,
            f"{node.get_name()}: anchor sets",
            node.get_fully_qualified_name(),
            dropped=dropped,
            subscribers=subscribers,
        )
        stamp = node.get_clock().now().to_msg()
        return DiagnosticArray(header=Header(stamp=stamp), status=[status])

    def status(
        self,
        service: AnchorService,
        name: str,
        hardware_id: str,
        dropped: TrackQueueCounts | None = None,
        subscribers: Mapping[str, int] | None = None,
    ) -> DiagnosticStatus:
        """The node's status: map, sets, counts, drops, active outputs, latency percentiles.

        Args:
            service: the node's service (map in force, sets).
            name: the status name (``<node name>: anchor sets``).
            hardware_id: the node's fully qualified name.
            dropped: the input queue's counts (superseded and overflowed states are dropped).
            subscribers: subscriptions per output now (an output is active while > 0).

        Returns:
            ERROR while no map is in force and the last map was refused, WARN until a map is
            loaded or while the map in force was kept because the last one was refused, else OK.
        """
        state = service.map_state
        values: list[tuple[str, str]] = [
            ("map_loaded", str(state is not None).lower()),
            ("map_id", state.map_id if state is not None else ""),
            ("map_lanes", str(len(state.vector_map.lanes)) if state is not None else "0"),
            ("maps_received", str(self.maps_received)),
        ]
        values += [(f"maps_rejected.{c}", str(n)) for c, n in self.maps_rejected.items()]
        values.append(("sets_loaded", str(len({s.name for s in service.sets.values()}))))
        values += [(f"set.{key}", f"{s.name} (K={s.size})") for key, s in service.sets.items()]
        values.append(("sets_published", str(self.sets_published)))
        values.append(("manifests_loaded", str(self.manifests_loaded)))
        values.append(("manifests_rejected", str(self.manifests_rejected)))
        c = dropped if dropped is not None else TrackQueueCounts(0, 0, 0, 0, 0)
        values += [
            ("dropped", str(c.dropped)),
            ("dropped.superseded", str(c.superseded)),
            ("dropped.overflow", str(c.overflowed)),
            ("input_waiting", str(c.waiting)),
        ]
        subs = dict(subscribers or {})
        active = [k for k in OUTPUTS if subs.get(k, 0) > 0]
        values.append(("outputs_active", ",".join(active)))
        values += [(f"output.{k}.active", str(subs.get(k, 0) > 0).lower()) for k in LAZY_OUTPUTS]
        values += [(f"published.{k}", str(n)) for k, n in self.published.items()]
        values.append(("service_requests", str(self.service_requests)))
        values.append(("service_rejected", str(self.service_rejected)))
        values.append(("answered", str(self.answered)))
        values.append(("answered.direct", str(self.answered_direct)))
        values.append(("answered.queued", str(self.answered_queued)))
        values.append(("markers_published", str(self.markers_published)))
        values += [(f"dac_mode.{m}", str(n)) for m, n in self.dac_modes.items()]
        values.append(("lost", str(self.lost)))
        values.append(("rejected", str(sum(self.rejected.values()))))
        values += [(f"rejected.{c}", str(n)) for c, n in self.rejected.items()]
        values.append(("latency_samples", str(self.latency.filled)))
        values += [
            (f"latency_{k}_ms", f"{v:.3f}") for k, v in self.latency.percentiles_ms().items()
        ]
        refused = self.last_map_rejected
        if state is None and refused is not None:
            level = DiagnosticStatus.ERROR
            message = f"map refused ({refused}) and no map in force: track states are not answered"
        elif state is None:
            level, message = DiagnosticStatus.WARN, "no map yet: track states are not answered"
        elif refused is not None:
            level = DiagnosticStatus.WARN
            message = f"last map refused ({refused}): answering on map {state.map_id}"
        elif sum(self.rejected.values()):
            level, message = DiagnosticStatus.OK, "answering (some inputs rejected)"
        else:
            level, message = DiagnosticStatus.OK, "answering"
        return DiagnosticStatus(
            level=level,
            name=name,
            message=message,
            hardware_id=hardware_id,
            values=[KeyValue(key=k, value=v) for k, v in values],
        )
