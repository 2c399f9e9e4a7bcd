"""The focal track of an AV2 scenario and its actor-frame future (SPEC section 2).

The paper keeps focal tracks "of object type car" with all 110 steps; every other focal track is
skipped with one of the :data:`SKIP_REASONS`, which dataset scans count.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, TypeAlias

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat32, NDArrayFloat64, NDArrayInt
from trajset_ros.core.constants import CURRENT_STEP, NUM_OBSERVED_STEPS, NUM_TOTAL_STEPS
from trajset_ros.core.errors import ArgumentError
from trajset_ros.core.geometry import to_actor_frame, to_map_frame

SkipReason: TypeAlias = str
"""Why a scenario is not used; one of :data:`SKIP_REASONS`."""

SKIP_NOT_VEHICLE: Final[SkipReason] = "not_vehicle"
SKIP_MISSING_STEPS: Final[SkipReason] = "missing_steps"
SKIP_NON_FINITE: Final[SkipReason] = "non_finite_state"
SKIP_NO_FOCAL: Final[SkipReason] = "no_focal_track"
SKIP_BAD_SCENARIO: Final[SkipReason] = "bad_scenario_file"
SKIP_MISSING_MAP: Final[SkipReason] = "missing_map"
SKIP_BAD_MAP: Final[SkipReason] = "bad_map_file"
# A map without drivable area: the node refuses it (no DAC), so the build does not use it.
SKIP_NO_DRIVABLE_AREA: Final[SkipReason] = "no_drivable_area"
SKIP_REASONS: Final[tuple[SkipReason, ...]] = (
    SKIP_NOT_VEHICLE,
    SKIP_MISSING_STEPS,
    SKIP_NON_FINITE,
    SKIP_NO_FOCAL,
    SKIP_BAD_SCENARIO,
    SKIP_MISSING_MAP,
    SKIP_BAD_MAP,
    SKIP_NO_DRIVABLE_AREA,
)

KEPT_OBJECT_TYPE: Final[str] = "vehicle"  # av2 ObjectType.VEHICLE: the paper's "car"


@dataclass(frozen=True, eq=False)
class FocalTrack:
    """The focal track of one AV2 scenario, in the city (map) frame.

    Arrays hold the rows the scenario has for the track, sorted by timestep; a usable track
    (:func:`check_focal` returns None) has all 110 of them, ``timesteps == arange(110)``.

    Attributes:
        scenario_id: the scenario's id.
        track_id: the focal track id (``focal_track_id`` of the scenario).
        object_type: av2 ``ObjectType`` value (``vehicle``, ``bus``, ``pedestrian``, ...).
        city_name: the scenario's city.
        timesteps: (T,) int64 timesteps present, ascending.
        positions: (T, 2) float64 box-centre positions (x, y), metres.
        headings: (T,) float64 headings, radians, in the city frame.
        velocities: (T, 2) float64 velocities (vx, vy), m/s.
    """

    scenario_id: str
    track_id: str
    object_type: str
    city_name: str
    timesteps: NDArrayInt
    positions: NDArrayFloat64
    headings: NDArrayFloat64
    velocities: NDArrayFloat64

    def _row(self, timestep: int) -> int:
        idx = np.flatnonzero(self.timesteps == timestep)
        if len(idx) == 0:
            raise ArgumentError(
                "timestep",
                f"scenario {self.scenario_id}: focal track {self.track_id} has no state at "
                f"timestep {timestep}",
            )
        return int(idx[0])

    def _require_full(self) -> None:
        if not has_all_steps(self.timesteps):
            raise ArgumentError(
                "timesteps",
                f"scenario {self.scenario_id}: focal track {self.track_id} has "
                f"{len(self.timesteps)} of {NUM_TOTAL_STEPS} steps",
            )

    @property
    def position_at_current(self) -> NDArrayFloat64:
        """(2,) position at t=49, the actor-frame origin."""
        return np.asarray(self.positions[self._row(CURRENT_STEP)], dtype=np.float64)

    @property
    def heading_at_current(self) -> float:
        """Heading at t=49 (radians), the actor-frame x axis."""
        return float(self.headings[self._row(CURRENT_STEP)])

    @property
    def velocity_at_current(self) -> NDArrayFloat64:
        """(2,) velocity at t=49, m/s."""
        return np.asarray(self.velocities[self._row(CURRENT_STEP)], dtype=np.float64)

    @property
    def speed_at_current(self) -> float:
        """Speed at t=49, m/s."""
        return float(np.hypot(*self.velocity_at_current))

    def future_map(self) -> NDArrayFloat64:
        """(60, 2) true future t=50..109 in the city frame.

        Raises:
            ValueError: the track does not have all 110 steps.
        """
        self._require_full()
        return self.positions[NUM_OBSERVED_STEPS:]

    def future_local(self) -> NDArrayFloat32:
        """(60, 2) float32 true future t=50..109 in the actor frame (Algorithm 1, lines 3-4).

        ``local = (xy - p49) @ R(h49)``; :meth:`to_map` inverts it.

        Raises:
            ValueError: the track does not have all 110 steps.
        """
        return self.to_local(self.future_map()).astype(np.float32)

    def to_local(self, xy: NDArrayFloat64) -> NDArrayFloat64:
        """(..., 2) city-frame points in this track's actor frame (float64)."""
        return to_actor_frame(xy, self.position_at_current, self.heading_at_current)

    def to_map(self, local: NDArrayFloat64 | NDArrayFloat32) -> NDArrayFloat64:
        """(..., 2) actor-frame points back in the city frame (inverse of :meth:`to_local`)."""
        return to_map_frame(local, self.position_at_current, self.heading_at_current)


def has_all_steps(timesteps: NDArrayInt) -> bool:
    """Whether ``timesteps`` is exactly 0..109."""
    return len(timesteps) == NUM_TOTAL_STEPS and bool(
        np.array_equal(timesteps, np.arange(NUM_TOTAL_STEPS))
    )


def check_focal(track: FocalTrack) -> SkipReason | None:
    """Whether the paper's filter keeps a focal track (SPEC section 2).

    Args:
        track: the focal track.

    Returns:
        None when the track is a vehicle with all 110 steps and finite states, else the
        reason to skip it (:data:`SKIP_NOT_VEHICLE`, :data:`SKIP_MISSING_STEPS`,
        :data:`SKIP_NON_FINITE`), checked in that order.
    """
    if track.object_type != KEPT_OBJECT_TYPE:
        return SKIP_NOT_VEHICLE
    if not has_all_steps(track.timesteps):
        return SKIP_MISSING_STEPS
    finite = (
        np.isfinite(track.positions).all()
        and np.isfinite(track.headings).all()
        and np.isfinite(track.velocities).all()
    )
    if not finite:
        return SKIP_NON_FINITE
    return None
