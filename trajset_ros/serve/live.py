"""Changing a running service's settings and sets between answers, never during one.

:class:`LiveService` wraps an :class:`~trajset_ros.serve.anchor_service.AnchorService` and the
lock its answers run under (the node's answer lock). Three kinds of change:

- settings that do not shape the map state (classifier fields, ``dac_min_kept``,
  ``output_frame``): swapped in under the lock, the next answer uses them;
- settings that do (``dac_enabled``, ``raster_resolution_m``, ``dac_margin_m``: the drivable
  area is built from them): kept pending (the other fields of the change apply at once) while
  the map in force is rebuilt with them in the background
  (:class:`~trajset_ros.serve.map_builder.MapBuilder`, with this object as its target), then
  settings and map are swapped in together under the lock, so no answer sees new settings on a
  map built with the old ones; a map arriving meanwhile is built with them too;
- a new manifest: its sets are loaded off the answering thread (:meth:`load_sets`), then the
  sets, their arc lengths and the cluster scheme are swapped in together under the lock
  (:meth:`swap_sets`): no answer mixes two builds.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Final

from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.map_state import MapState, build_map_state, parse_map_json
from trajset_ros.serve.settings import ServiceSettings

MAP_SHAPING_FIELDS: Final[tuple[str, ...]] = ("dac_enabled", "raster_resolution_m", "dac_margin_m")
"""The service settings a map state is built from (a change rebuilds the map in force)."""


def shapes_map(old: ServiceSettings, new: ServiceSettings) -> bool:
    """Whether going from ``old`` to ``new`` changes how map states are built."""
    return any(getattr(old, f) != getattr(new, f) for f in MAP_SHAPING_FIELDS)


class LiveService:
    """Settings, map and set swaps of one service (see the module docstring).

    Args:
        service: the service the node answers with.
        lock: the lock every answer runs under.
    """

    def __init__(self, service: AnchorService, lock: threading.Lock) -> None:
        self.service = service
        self.lock = lock
        self._pending: ServiceSettings | None = None
        self._built_with: dict[int, tuple[ServiceSettings, bytes | str]] = {}
        self._map_data: bytes | str | None = None
        self._guard = threading.Lock()

    @property
    def settings(self) -> ServiceSettings:
        """The settings the next answers will use once any pending map rebuild is in."""
        with self._guard:
            return self._pending if self._pending is not None else self.service.settings

    # ----------------------------------------------------------------- MapTarget (MapBuilder)
    def prepare_map(
        self, data: bytes | str, source: str, superseded: Callable[[], bool] | None = None
    ) -> MapState:
        """Parse and build a map with the settings in force or pending (not installed).

        Raises:
            MapRejectedError: as ``AnchorService.prepare_map``.
        """
        s = self.settings
        state = build_map_state(
            parse_map_json(data, source),
            s.dac_enabled,
            s.raster_resolution_m,
            superseded,
            s.dac_margin_m,
        )
        with self._guard:
            self._built_with[id(state)] = (s, data)
        return state

    def install_map(self, state: MapState) -> None:
        """Make a built state the one in force, with the settings it was built with."""
        with self._guard:
            built = self._built_with.pop(id(state), None)
            self._built_with.clear()  # states built before it are superseded
        with self.lock:
            if built is not None:
                settings, data = built
                self._map_data = data
                self.service.settings = self._merged(settings)
                with self._guard:
                    if self._pending is not None and not shapes_map(settings, self._pending):
                        self._pending = None
            self.service.install_map(state)

    def _merged(self, built: ServiceSettings) -> ServiceSettings:
        """The latest settings, with the map-shaping fields the state was built with."""
        latest = self.settings
        return dataclasses.replace(latest, **{f: getattr(built, f) for f in MAP_SHAPING_FIELDS})

    # ----------------------------------------------------------------------------- changes
    def retune(self, settings: ServiceSettings) -> bytes | str | None:
        """Apply new settings: at once, or pending a rebuild of the map in force.

        Returns:
            The map in force's message data when it must be rebuilt with them (the caller
            submits it to the map builder), else None (already in force).
        """
        with self.lock:
            current = self.service.settings
            rebuild = self.service.map_state is not None and self._map_data is not None
            if not (rebuild and shapes_map(current, settings)):
                self.service.settings = settings
                with self._guard:
                    self._pending = None
                return None
            # the other fields at once; the map-shaping ones with the rebuilt map
            kept = {f: getattr(current, f) for f in MAP_SHAPING_FIELDS}
            self.service.settings = dataclasses.replace(settings, **kept)
            with self._guard:
                self._pending = settings
            return self._map_data

    def load_sets(self, path: Path | str) -> AnchorService:
        """Load a manifest's served sets (off the answering thread; not in force yet).

        Raises:
            ArtifactError: a missing, corrupt or mismatching manifest or set file.
        """
        return AnchorService.from_manifest(path, self.service.settings)

    def swap_sets(self, loaded: AnchorService, then: Callable[[], None] | None = None) -> None:
        """Put the sets of ``loaded`` in force, all at once, between two answers.

        Args:
            loaded: as :meth:`load_sets` returned (its helper threads are stopped).
            then: called under the same lock after the swap (e.g. the node's set digests).
        """
        with self.lock:
            svc = self.service
            svc.sets, svc.arcs, svc.scheme = loaded.sets, loaded.arcs, loaded.scheme
            if then is not None:
                then()
        loaded.close()
