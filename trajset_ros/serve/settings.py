"""How the service answers: :class:`ServiceSettings`, validated in one place (the node's too)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Final

from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.core.errors import ArgumentError
from trajset_ros.dac.margin import MAX_MARGIN_M
from trajset_ros.dac.prune import MAX_OWN_RADIUS_M, PruneRule

OUTPUT_FRAME_MAP: Final[str] = "map"
OUTPUT_FRAME_ACTOR: Final[str] = "actor"
OUTPUT_FRAMES: Final[tuple[str, str]] = (OUTPUT_FRAME_MAP, OUTPUT_FRAME_ACTOR)
DEFAULT_MAP_FRAME: Final[str] = "map"
MAX_RASTER_RESOLUTION_M: Final[float] = 5.0

MAX_KERNEL_THREADS: Final[int] = 16
MAX_DAC_MIN_KEPT: Final[int] = 100_000
DEFAULT_DAC_MARGIN_M: Final[float] = 1.0
"""Chosen on the tuning windows by ``bench/prune_tuning.py`` (docs/pruning.md)."""
DEFAULT_DAC_MIN_KEPT: Final[int] = 100
"""Chosen on the tuning windows by ``bench/prune_tuning.py`` (docs/pruning.md)."""
DEFAULT_DAC_OFF_ROAD_UNPRUNED: Final[bool] = True
"""Chosen on the tuning windows by ``bench/prune_tuning.py`` (docs/pruning.md)."""
DEFAULT_DAC_OWN_RADIUS_M: Final[float] = 0.0
"""Chosen on the tuning windows by ``bench/prune_tuning.py`` (docs/pruning.md)."""


class ServiceSettingsError(ArgumentError):
    """Service settings out of range; ``field`` names the field (the message starts with it)."""


@dataclass(frozen=True)
class ServiceSettings:
    """How the service answers a track.

    Attributes:
        classifier: Algorithm 1 settings (SPEC section 3).
        dac_enabled: prune anchors that leave the drivable area.
        dac_margin_m: a point within this distance of the drivable area counts as inside
            (0: the strict rule; ``trajset_ros.dac.margin``).
        dac_min_kept: when fewer anchors survive, serve the ``dac_min_kept`` with the fewest
            points outside, flagged as a fallback (0: strict; an answer with no surviving
            anchor is then invalid; ``trajset_ros.dac.prune``).
        dac_off_road_unpruned: serve every anchor to an agent whose pose lies outside the
            (grown) drivable area: it is never pruned as if it stood on it.
        dac_own_radius_m: an anchor that stays within this distance of the agent's pose is
            kept whatever the area (0: off).
        raster_resolution_m: cell size of the drivable-area raster.
        output_frame: ``map`` (anchors placed at the pose) or ``actor`` (anchors as stored;
            the DAC check still uses the placed set).
        map_frame: the frame id the focal-track messages must carry.
        kernel_threads: threads the DAC pass of an answer is split over (1: the calling
            thread alone; the node also splits its message filling over :attr:`pool`).
    """

    classifier: ClassifierSettings = field(default_factory=ClassifierSettings)
    dac_enabled: bool = True
    dac_margin_m: float = DEFAULT_DAC_MARGIN_M
    dac_min_kept: int = DEFAULT_DAC_MIN_KEPT
    dac_off_road_unpruned: bool = DEFAULT_DAC_OFF_ROAD_UNPRUNED
    dac_own_radius_m: float = DEFAULT_DAC_OWN_RADIUS_M
    raster_resolution_m: float = 0.1
    output_frame: str = OUTPUT_FRAME_MAP
    map_frame: str = DEFAULT_MAP_FRAME
    kernel_threads: int = 1

    def __post_init__(self) -> None:
        """Validate the fields (the one place these rules are checked; the node's too).

        Raises:
            ServiceSettingsError: a field out of range, naming it.
        """
        if self.output_frame not in OUTPUT_FRAMES:
            raise ServiceSettingsError(
                "output_frame", f"expected one of {OUTPUT_FRAMES}, got {self.output_frame!r}"
            )
        res = self.raster_resolution_m
        if not (math.isfinite(res) and 0.0 < res <= MAX_RASTER_RESOLUTION_M):
            raise ServiceSettingsError(
                "raster_resolution_m",
                f"expected a value in (0, {MAX_RASTER_RESOLUTION_M:g}] m, got {res}",
            )
        margin = self.dac_margin_m
        if not (math.isfinite(margin) and 0.0 <= margin <= MAX_MARGIN_M):
            raise ServiceSettingsError(
                "dac_margin_m", f"expected a value in [0, {MAX_MARGIN_M:g}] m, got {margin}"
            )
        if not 0 <= self.dac_min_kept <= MAX_DAC_MIN_KEPT:
            raise ServiceSettingsError(
                "dac_min_kept", f"expected 0..{MAX_DAC_MIN_KEPT}, got {self.dac_min_kept}"
            )
        own = self.dac_own_radius_m
        if not (math.isfinite(own) and 0.0 <= own <= MAX_OWN_RADIUS_M):
            raise ServiceSettingsError(
                "dac_own_radius_m", f"expected a value in [0, {MAX_OWN_RADIUS_M:g}] m, got {own}"
            )
        if not self.map_frame.strip():
            raise ServiceSettingsError("map_frame", "must not be empty")
        if not 1 <= self.kernel_threads <= MAX_KERNEL_THREADS:
            raise ServiceSettingsError(
                "kernel_threads", f"expected 1..{MAX_KERNEL_THREADS}, got {self.kernel_threads}"
            )

    @cached_property
    def prune_rule(self) -> PruneRule:
        """The pruning rule these settings name (``trajset_ros.dac.prune``), built once."""
        return PruneRule(
            min_kept=self.dac_min_kept,
            off_road_unpruned=self.dac_off_road_unpruned,
            own_radius_m=self.dac_own_radius_m,
            margin_m=self.dac_margin_m,
        )
