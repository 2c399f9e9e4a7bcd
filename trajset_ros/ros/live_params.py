"""Live parameters: the ``live`` ones of :data:`~trajset_ros.ros.params.PARAMS`, set at runtime.

``ros2 param set /trajset_node dac.margin_m 1.0`` (or a ``SetParameters`` call) goes through
:meth:`LiveParameters.on_set`: the new values are validated by the same layer as at start
(:func:`~trajset_ros.ros.params.node_settings`, each rule in the settings object owning it) and
refused as a whole with the reason (``successful`` false, the node unchanged), or applied:

- ``markers.enabled``, ``markers.max_anchors``: the next answer's markers;
- the classifier fields, ``dac.min_kept``, ``dac.off_road_unpruned``, ``dac.own_radius_m``,
  ``output_frame``: the next answer;
- ``dac.enabled``, ``dac.raster_resolution_m``, ``dac.margin_m``: the map in force is rebuilt
  with them in the background; settings and map come into force together
  (:class:`~trajset_ros.serve.live.LiveService`);
- ``manifest_path``: the manifest is checked at once (a bad one is refused with its reason),
  its sets are loaded in the background and swapped in between two answers, then republished
  on ``~/output/sets``; no answer mixes two builds.

The read-only parameters (``kernel_threads``, the depths, ...) are refused by rclpy itself.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Any, Final

from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter

from trajset_ros.core.errors import TrajsetError
from trajset_ros.ros.params import PARAMS, converted, node_settings
from trajset_ros.sets.artifacts import load_manifest

_SPECS: Final = {s.name: s for s in PARAMS}
MANIFEST_PARAM: Final[str] = "manifest_path"


class LiveParameters:
    """The set-parameters callback of one ``TrajsetNode`` (see the module docstring).

    Args:
        node: the node (``params``, ``settings``, ``outputs``, ``live``, ``map_builder``,
            ``counters``, the logger); the callback is registered on it.
    """

    def __init__(self, node: Any) -> None:
        self.node = node
        self._loader: threading.Thread | None = None
        node.add_on_set_parameters_callback(self.on_set)

    def on_set(self, params: Sequence[Parameter]) -> SetParametersResult:
        """Validate and apply a set of parameter changes, or refuse them all with the reason."""
        node = self.node
        changed = {p.name: p.value for p in params if p.name in _SPECS}
        if not changed:
            return SetParametersResult(successful=True)
        try:
            values = {**node.params}
            for name, value in changed.items():
                values[name] = converted(_SPECS[name], value)
            settings = node_settings(values)
            if MANIFEST_PARAM in changed and values[MANIFEST_PARAM] != node.params[MANIFEST_PARAM]:
                try:
                    load_manifest(settings.manifest_path)  # refused now, with its reason
                except TrajsetError as exc:
                    raise TrajsetError(f"parameter '{MANIFEST_PARAM}': {exc}") from exc
            else:
                changed.pop(MANIFEST_PARAM, None)
        except TrajsetError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        node.params, node.settings = values, settings
        node.outputs.markers_enabled = settings.markers_enabled
        node.outputs.max_marker_anchors = settings.max_marker_anchors
        rebuild = node.live.retune(settings.service)
        if rebuild is not None:
            node.map_builder.submit(rebuild, source="parameters (map rebuilt)")
        if MANIFEST_PARAM in changed:
            self._load(settings.manifest_path)
        node.get_logger().info(f"parameters set: {', '.join(sorted(changed))}")
        return SetParametersResult(successful=True)

    def _load(self, path: str) -> None:
        self._loader = threading.Thread(
            target=self._swap, args=(path,), name="trajset_manifest", daemon=True
        )
        self._loader.start()

    def _swap(self, path: str) -> None:
        node = self.node
        try:
            loaded = node.live.load_sets(path)
        except Exception as exc:  # the sets in force stay
            node.counters.manifests_rejected += 1
            node.get_logger().error(f"manifest_path '{path}' refused, sets kept: {exc}")
            return
        outputs = node.outputs

        def digests() -> None:
            outputs.set_digests(loaded.sets)

        node.live.swap_sets(loaded, then=digests)
        node.counters.manifests_loaded += 1
        outputs.publish_sets(node.service.sets, path, node.get_clock().now().to_msg())
        sets = ", ".join(f"{t}={s.name}" for t, s in node.service.sets.items())
        node.get_logger().info(f"manifest {path} in force: sets {sets}")

    def wait_loaded(self, timeout: float | None = None) -> bool:
        """Wait for a manifest being loaded in the background; True when none is."""
        if self._loader is not None:
            self._loader.join(timeout)
            return not self._loader.is_alive()
        return True
