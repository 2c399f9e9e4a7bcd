"""The node's parameters: the declared table, their descriptors and the one validation layer.

Every parameter is declared up front (typed, described, with a range where numeric; read-only
unless marked ``live``: those are applied at runtime by :mod:`trajset_ros.ros.live_params`).
Each rule is checked once, by the settings object that owns the field:
classifier fields by :class:`~trajset_ros.classify.settings.ClassifierSettings`, service
fields by :class:`~trajset_ros.serve.settings.ServiceSettings`, the node's own fields by
:class:`NodeSettings`. This module declares, converts types (``< 0`` -> None for the unbounded
classifier bounds) and turns a settings error into a :class:`ParameterError` naming the
parameter. Defaults come from those settings classes where they have one; the node-only
defaults are the table's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.node import Node

from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.core.errors import TrajsetError
from trajset_ros.dac.margin import MAX_MARGIN_M
from trajset_ros.dac.prune import MAX_OWN_RADIUS_M
from trajset_ros.serve.settings import (
    MAX_DAC_MIN_KEPT,
    MAX_KERNEL_THREADS,
    MAX_RASTER_RESOLUTION_M,
    ServiceSettings,
)

GROUP_CLASSIFIER: Final[str] = "classifier"
GROUP_SERVICE: Final[str] = "service"
GROUP_NODE: Final[str] = "node"
MAX_EXECUTOR_THREADS: Final[int] = 16
MIN_LATENCY_WINDOW: Final[int] = 10
UNBOUNDED: Final[float] = -1.0
"""The parameter value of an unset (None) classifier bound: any value < 0 means None."""


class ParameterError(TrajsetError):
    """A parameter value the node refuses; the message names the parameter."""


class NodeSettingsError(TrajsetError):
    """Node settings out of range; the message starts with the field's name."""


@dataclass(frozen=True)
class NodeSettings:
    """Everything the node is configured with (the service's settings and its own).

    Attributes:
        manifest_path: manifest.json of a set folder, or the folder.
        service: how the service answers (classifier settings included).
        markers_enabled: publish ``~/output/markers`` (while subscribed).
        max_marker_anchors: cap on the anchors drawn in the markers.
        diagnostics_period_s: period of ``/diagnostics``.
        latency_window: answers covered by the latency percentiles.
        input_depth: queue depth of ``~/input/focal_track``.
        executor_threads: threads of the executor ``main()`` spins.
        output_depth: queue depth of the outputs.
    """

    manifest_path: str
    service: ServiceSettings
    markers_enabled: bool
    max_marker_anchors: int
    diagnostics_period_s: float
    latency_window: int
    input_depth: int
    executor_threads: int
    output_depth: int

    def __post_init__(self) -> None:
        """Validate the node's own fields.

        Raises:
            NodeSettingsError: a field out of range, naming it.
        """
        if not self.manifest_path.strip():
            raise NodeSettingsError("manifest_path: must not be empty")
        for name, value, low in (
            ("max_marker_anchors", self.max_marker_anchors, 1),
            ("latency_window", self.latency_window, MIN_LATENCY_WINDOW),
            ("input_depth", self.input_depth, 1),
            ("output_depth", self.output_depth, 1),
        ):
            if value < low:
                raise NodeSettingsError(f"{name}: must be >= {low}, got {value}")
        if not 1 <= self.executor_threads <= MAX_EXECUTOR_THREADS:
            raise NodeSettingsError(
                f"executor_threads: must be in [1, {MAX_EXECUTOR_THREADS}], "
                f"got {self.executor_threads}"
            )
        period = self.diagnostics_period_s
        if not (math.isfinite(period) and period > 0):
            raise NodeSettingsError(
                f"diagnostics_period_s: must be a finite number > 0, got {period}"
            )


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter.

    Attributes:
        name: the ROS parameter name.
        group: which settings object takes it (``classifier``, ``service`` or ``node``).
        field: the field it sets there.
        default: the declared default (its type is the parameter's type).
        description: the descriptor's text.
        float_range: descriptor range of a double parameter.
        int_range: descriptor range of an integer parameter.
        none_below_zero: a value < 0 sets the field to None (an unbounded classifier bound).
        live: settable while the node runs (``ros2 param set``; :mod:`trajset_ros.ros.live_params`);
            else read-only (restart to change).
    """

    name: str
    group: str
    field: str
    default: bool | int | float | str
    description: str
    float_range: tuple[float, float] | None = None
    int_range: tuple[int, int] | None = None
    none_below_zero: bool = False
    live: bool = False

    def setting(self, value: Any) -> Any:
        """The settings field value of a parameter value."""
        if self.none_below_zero and value < 0:
            return None
        return value


_CLASSIFIER: Final[ClassifierSettings] = ClassifierSettings()
_SERVICE: Final[ServiceSettings] = ServiceSettings()


def _bound(value: float | None) -> float:
    return UNBOUNDED if value is None else value


PARAMS: Final[tuple[ParamSpec, ...]] = (
    ParamSpec(
        "manifest_path",
        GROUP_NODE,
        "manifest_path",
        "",
        "manifest.json of a set folder, or the folder",
        live=True,
    ),
    ParamSpec(
        "map_frame",
        GROUP_SERVICE,
        "map_frame",
        _SERVICE.map_frame,
        "frame id the focal-track poses must carry",
    ),
    ParamSpec(
        "classifier.search_radius_m",
        GROUP_CLASSIFIER,
        "search_radius_m",
        _CLASSIFIER.search_radius_m,
        "candidate lanes: centerline within this distance of the position (m)",
        float_range=(0.0, 1000.0),
        live=True,
    ),
    ParamSpec(
        "classifier.heading_threshold_deg",
        GROUP_CLASSIFIER,
        "heading_threshold_deg",
        _CLASSIFIER.heading_threshold_deg,
        "candidate lanes: local direction within this angle of the heading (deg)",
        float_range=(0.0, 180.0),
        live=True,
    ),
    ParamSpec(
        "classifier.max_goal_distance_m",
        GROUP_CLASSIFIER,
        "max_goal_distance_m",
        _bound(_CLASSIFIER.max_goal_distance_m),
        "fixed cap on the goal search's travelled centerline length (m); < 0: no cap",
        none_below_zero=True,
        live=True,
    ),
    ParamSpec(
        "classifier.dfs_roots",
        GROUP_CLASSIFIER,
        "dfs_roots",
        _CLASSIFIER.dfs_roots,
        "DFS from the source lane only, or from every candidate (the paper's text)",
        live=True,
    ),
    ParamSpec(
        "classifier.goal_horizon_s",
        GROUP_CLASSIFIER,
        "goal_horizon_s",
        _bound(_CLASSIFIER.goal_horizon_s),
        "goal search reach bound: speed * horizon + goal_margin_m (s); < 0: unbounded",
        none_below_zero=True,
        live=True,
    ),
    ParamSpec(
        "classifier.goal_margin_m",
        GROUP_CLASSIFIER,
        "goal_margin_m",
        _CLASSIFIER.goal_margin_m,
        "margin of the speed-dependent DFS bound (m)",
        live=True,
    ),
    ParamSpec(
        "classifier.tag_rule",
        GROUP_CLASSIFIER,
        "tag_rule",
        _CLASSIFIER.tag_rule,
        "tag 1 if any goal lane is an intersection lane, or if the first one is",
        live=True,
    ),
    ParamSpec(
        "dac.enabled",
        GROUP_SERVICE,
        "dac_enabled",
        _SERVICE.dac_enabled,
        "prune anchors that leave the drivable area",
        live=True,
    ),
    ParamSpec(
        "dac.raster_resolution_m",
        GROUP_SERVICE,
        "raster_resolution_m",
        _SERVICE.raster_resolution_m,
        "cell size of the drivable-area raster (m)",
        float_range=(0.0, MAX_RASTER_RESOLUTION_M),
        live=True,
    ),
    ParamSpec(
        "dac.margin_m",
        GROUP_SERVICE,
        "dac_margin_m",
        _SERVICE.dac_margin_m,
        "a point within this distance of the drivable area counts as inside (m; 0: strict)",
        float_range=(0.0, MAX_MARGIN_M),
        live=True,
    ),
    ParamSpec(
        "dac.min_kept",
        GROUP_SERVICE,
        "dac_min_kept",
        _SERVICE.dac_min_kept,
        "fewer anchors inside: serve this many with the fewest points outside, flagged "
        "dac_fallback (0: strict; no anchor inside is then an invalid answer)",
        int_range=(0, MAX_DAC_MIN_KEPT),
        live=True,
    ),
    ParamSpec(
        "dac.off_road_unpruned",
        GROUP_SERVICE,
        "dac_off_road_unpruned",
        _SERVICE.dac_off_road_unpruned,
        "an agent whose pose lies off the (grown) drivable area is served every anchor, "
        "dac_mode off_road_unpruned (false: pruned like any other)",
        live=True,
    ),
    ParamSpec(
        "dac.own_radius_m",
        GROUP_SERVICE,
        "dac_own_radius_m",
        _SERVICE.dac_own_radius_m,
        "an anchor that stays within this distance of the agent's pose is kept (m; 0: off)",
        float_range=(0.0, MAX_OWN_RADIUS_M),
        live=True,
    ),
    ParamSpec(
        "output_frame",
        GROUP_SERVICE,
        "output_frame",
        _SERVICE.output_frame,
        "map: anchors placed at the track's pose; actor: anchors in the track's frame",
        live=True,
    ),
    ParamSpec(
        "markers.enabled",
        GROUP_NODE,
        "markers_enabled",
        True,
        "publish ~/output/markers (one LINE_LIST per answer; built only while subscribed)",
        live=True,
    ),
    ParamSpec(
        "markers.max_anchors",
        GROUP_NODE,
        "max_marker_anchors",
        50,
        "cap on the anchors drawn in the markers (the set's first ones)",
        int_range=(1, 100_000),
        live=True,
    ),
    ParamSpec(
        "diagnostics_period_s",
        GROUP_NODE,
        "diagnostics_period_s",
        1.0,
        "period of /diagnostics (s)",
        float_range=(0.0, 3600.0),
    ),
    ParamSpec(
        "latency_window",
        GROUP_NODE,
        "latency_window",
        2000,
        "number of recent answers the latency percentiles cover",
        int_range=(MIN_LATENCY_WINDOW, 1_000_000),
    ),
    ParamSpec(
        "input_depth",
        GROUP_NODE,
        "input_depth",
        1000,
        "DDS history depth of ~/input/focal_track and the most tracks waiting in the input "
        "queue (a burst beyond it while an answer runs is replaced in DDS unseen)",
        int_range=(1, 100_000),
    ),
    ParamSpec(
        "executor_threads",
        GROUP_NODE,
        "executor_threads",
        1,
        "threads of the executor main() spins (1: single-threaded, lowest latency, a new map "
        "blocks answers while it builds; >= 2: answers continue on the old map meanwhile)",
        int_range=(1, MAX_EXECUTOR_THREADS),
    ),
    ParamSpec(
        "kernel_threads",
        GROUP_SERVICE,
        "kernel_threads",
        2,  # the node's default; the library's (ServiceSettings) is 1
        "threads the DAC pass of an answer and the point-cloud filling are split over "
        "(1: the answering thread alone; the anchors alone are placed on one thread)",
        int_range=(1, MAX_KERNEL_THREADS),
    ),
    ParamSpec(
        "output_depth",
        GROUP_NODE,
        "output_depth",
        10,
        "queue depth of the output topics",
        int_range=(1, 100_000),
    ),
)

_PY_TO_PARAM_TYPE: Final[dict[type, int]] = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The descriptor of a parameter (type, description, range; read-only unless live)."""
    d = ParameterDescriptor(
        name=spec.name,
        type=_PY_TO_PARAM_TYPE[type(spec.default)],
        description=spec.description,
        read_only=not spec.live,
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


def converted(spec: ParamSpec, value: Any) -> Any:
    """A parameter value in its spec's Python type (an int for a double is widened).

    Raises:
        ParameterError: a value of another type.
    """
    expected = type(spec.default)
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
        raise ParameterError(
            f"parameter '{spec.name}': expected {expected.__name__}, got {value!r}"
        )
    return value


def declare_parameters(node: Node) -> dict[str, Any]:
    """Declare every parameter of :data:`PARAMS` on ``node``; their values, type-checked.

    Raises:
        ParameterError: a value of the wrong type or out of its descriptor's range.
    """
    values: dict[str, Any] = {}
    for spec in PARAMS:
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except Exception as exc:  # wrong type or out of the descriptor's range
            raise ParameterError(f"parameter '{spec.name}': {exc}") from exc
        values[spec.name] = converted(spec, param.value)
    return values


def read_parameters(node: Node) -> dict[str, Any]:
    """The current values of the parameters :func:`declare_parameters` declared, type-checked.

    Raises:
        ParameterError: a value of the wrong type.
    """
    return {spec.name: converted(spec, node.get_parameter(spec.name).value) for spec in PARAMS}


def _build(cls: Any, group: str, kwargs: dict[str, Any], values: Mapping[str, Any]) -> Any:
    try:
        return cls(**kwargs)
    except TrajsetError as exc:
        field, _, complaint = str(exc).partition(":")
        named = [s.name for s in PARAMS if s.group == group and s.field == field.strip()]
        if not named:
            raise ParameterError(f"parameter {group}: {exc}") from exc
        name = named[0]
        raise ParameterError(f"parameter '{name}' = {values[name]!r}: {complaint.strip()}") from exc


def node_settings(values: Mapping[str, Any]) -> NodeSettings:
    """The node's settings from its parameter values (as :func:`declare_parameters` returns).

    Raises:
        ParameterError: a value a settings object refuses, naming the parameter.
    """
    groups: dict[str, dict[str, Any]] = {GROUP_CLASSIFIER: {}, GROUP_SERVICE: {}, GROUP_NODE: {}}
    for spec in PARAMS:
        groups[spec.group][spec.field] = spec.setting(values[spec.name])
    classifier = _build(ClassifierSettings, GROUP_CLASSIFIER, groups[GROUP_CLASSIFIER], values)
    service = _build(
        ServiceSettings, GROUP_SERVICE, {**groups[GROUP_SERVICE], "classifier": classifier}, values
    )
    settings: NodeSettings = _build(
        NodeSettings, GROUP_NODE, {**groups[GROUP_NODE], "service": service}, values
    )
    return settings
