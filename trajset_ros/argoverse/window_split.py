"""Selecting and splitting sensor-log windows for evaluation (SPEC section 9).

Windows of one track overlap in time, so a tuning part and a reporting part must not share a
track: :func:`split_tracks` deals the tracks (never the windows) into two seeded halves. A
default is chosen on the ``tuning`` part and reported on the ``reporting`` part only. The deal
is stratified (SPEC section 9): each track falls in a stratum (:func:`track_strata`: moving or
standing, by the median future displacement of its windows) and each stratum is dealt on its
own, so both parts hold stationary and moving tracks. :func:`focal_displacement` is the
selection rule ``||p_109 - p_49||`` (the distance the focal track covers over the 6 s future).
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from trajset_ros.argoverse.sensor_log import SensorLog
from trajset_ros.argoverse.sensor_windows import Window
from trajset_ros.core.constants import CURRENT_STEP, NUM_TOTAL_STEPS

PART_TUNING: Final[str] = "tuning"
PART_REPORTING: Final[str] = "reporting"
PARTS: Final[tuple[str, str]] = (PART_TUNING, PART_REPORTING)
SPLIT_FILE: Final[str] = "split.json"
MOVING_DISPLACEMENT_M: Final[float] = 5.0
"""A window is *moving* when its focal track covers at least this over the future (SPEC 9)."""
STRATUM_MOVING: Final[str] = "moving"
STRATUM_STANDING: Final[str] = "standing"


def focal_displacement(log: SensorLog, window: Window) -> float:
    """Straight-line distance of the focal track from t=49 to t=109 of a window, in m.

    Args:
        log: the sensor log.
        window: one of its windows (the track covers all 110 frames).

    Returns:
        ``||p_109 - p_49||``.
    """
    track = log.tracks[window.track_id]
    f_now = window.start_frame + CURRENT_STEP
    f_end = window.start_frame + NUM_TOTAL_STEPS - 1
    idx = np.searchsorted(track.frames, [f_now, f_end])
    p = track.positions[idx]
    return float(np.hypot(*(p[1, :2] - p[0, :2])))


def _track_key(seed: int, track_id: str) -> bytes:
    return hashlib.sha256(f"{int(seed)}/split/{track_id}".encode()).digest()


@dataclass(frozen=True)
class TrackSplit:
    """Tracks dealt into a tuning half and a reporting half.

    Attributes:
        seed: the split's seed.
        tuning: track ids of the tuning part (sorted).
        reporting: track ids of the reporting part (sorted).
    """

    seed: int
    tuning: tuple[str, ...]
    reporting: tuple[str, ...]

    def part_of(self, track_id: str) -> str:
        """``tuning`` or ``reporting`` for a track of the split.

        Raises:
            KeyError: a track that is in neither part.
        """
        if track_id in self.tuning:
            return PART_TUNING
        if track_id in self.reporting:
            return PART_REPORTING
        raise KeyError(track_id)


def split_tracks(
    track_ids: Iterable[str], seed: int, strata: Mapping[str, str] | None = None
) -> TrackSplit:
    """Deal tracks into two halves by a seeded order, stratum by stratum.

    Within each stratum (all tracks in one when ``strata`` is None) the tracks are ordered by
    the sha256 of ``"<seed>/split/<track id>"`` and the first ``ceil(n / 2)`` go to the tuning
    part: a track's part depends only on the seed, the strata and the set of tracks, never on
    the order they are given in. With one stratum this is the unstratified deal.

    Args:
        track_ids: the tracks (duplicates allowed).
        seed: the split's seed.
        strata: track id -> stratum label (:func:`track_strata`); a track missing from it
            falls in stratum "".

    Returns:
        The split.
    """
    by_stratum: dict[str, list[str]] = {}
    for t in sorted(set(track_ids)):
        by_stratum.setdefault("" if strata is None else strata.get(t, ""), []).append(t)
    tuning: list[str] = []
    reporting: list[str] = []
    for label in sorted(by_stratum):
        ordered = sorted(by_stratum[label], key=lambda t: _track_key(seed, t))
        n_tuning = (len(ordered) + 1) // 2
        tuning.extend(ordered[:n_tuning])
        reporting.extend(ordered[n_tuning:])
    return TrackSplit(
        seed=int(seed), tuning=tuple(sorted(tuning)), reporting=tuple(sorted(reporting))
    )


def track_strata(log: SensorLog, windows: Sequence[Window]) -> dict[str, str]:
    """Each track's stratum, by the median future displacement of its windows.

    ``moving`` when that median is at least :data:`MOVING_DISPLACEMENT_M`, else ``standing``.

    Args:
        log: the sensor log.
        windows: the windows to be dealt (each track's stratum comes from its own windows).

    Returns:
        Track id -> :data:`STRATUM_MOVING` or :data:`STRATUM_STANDING`.
    """
    moved: dict[str, list[float]] = {}
    for w in windows:
        moved.setdefault(w.track_id, []).append(focal_displacement(log, w))
    return {
        t: STRATUM_MOVING if float(np.median(d)) >= MOVING_DISPLACEMENT_M else STRATUM_STANDING
        for t, d in moved.items()
    }


def select_windows(
    log: SensorLog, windows: Sequence[Window], min_displacement_m: float
) -> list[Window]:
    """The windows whose focal track covers at least ``min_displacement_m`` over the future."""
    if min_displacement_m <= 0.0:
        return list(windows)
    return [w for w in windows if focal_displacement(log, w) >= min_displacement_m]
