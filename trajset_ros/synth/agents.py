"""Other agents of a synthetic scene: the AV, vehicles, pedestrians and cyclists.

Every agent is a :class:`TrackStates` sequence with an AV2 object type and track category.
Vehicles drive random lane paths of the network with the same controller as the focal track;
the AV either follows the focal vehicle on its path or drives its own; cyclists ride BIKE
lanes; pedestrians walk along the outer road edge (on the sidewalk, outside the drivable area).
Tracks that are not scored are often fragments (a window of the 110 steps), as in AV2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.constants import NUM_TOTAL_STEPS
from trajset_ros.synth.motion import (
    LanePath,
    LongitudinalProfile,
    StopPoint,
    TrackStates,
    make_path,
    simulate_longitudinal,
    states_from_motion,
)
from trajset_ros.synth.network import RoadNetwork

CATEGORY_UNSCORED: Final[int] = 1
CATEGORY_SCORED: Final[int] = 2
CATEGORY_FOCAL: Final[int] = 3


@dataclass(frozen=True)
class AgentTrack:
    """One track of a scene.

    Attributes:
        track_id: AV2 track id (digits, or ``AV``).
        object_type: AV2 object type value (``vehicle``, ``pedestrian``, ...).
        category: AV2 track category (0 fragment, 1 unscored, 2 scored, 3 focal).
        states: the observed states.
    """

    track_id: str
    object_type: str
    category: int
    states: TrackStates


def random_walk_path(
    net: RoadNetwork,
    start_lane: int,
    rng: np.random.Generator,
    back_lanes: int = 2,
    min_length: float = 400.0,
) -> LanePath:
    """A lane path through ``start_lane``: a few predecessors back, random successors ahead.

    Args:
        net: the network.
        start_lane: a lane on the path.
        rng: random generator.
        back_lanes: how many predecessors to prepend (when they exist).
        min_length: stop extending forward once the path is this long.

    Returns:
        The path.
    """
    lane_type = net.lanes[start_lane].lane_type
    seq = [start_lane]
    for _ in range(back_lanes):
        preds = [
            p
            for p in net.lanes[seq[0]].predecessors
            if p in net.lanes and net.lanes[p].lane_type == lane_type
        ]
        if not preds:
            break
        seq.insert(0, preds[int(rng.integers(len(preds)))])
    length = sum(_len(net.lanes[i].centerline) for i in seq)
    while length < min_length:
        succ = [
            s
            for s in net.lanes[seq[-1]].successors
            if s in net.lanes and net.lanes[s].lane_type == lane_type
        ]
        if not succ:
            break
        nxt = succ[int(rng.integers(len(succ)))]
        seq.append(nxt)
        length += _len(net.lanes[nxt].centerline)
    lanes = [net.lanes[i] for i in seq]
    return make_path([ln.centerline for ln in lanes], seq, [ln.is_intersection for ln in lanes])


def _len(c: NDArrayFloat64) -> float:
    return float(np.linalg.norm(np.diff(c, axis=0), axis=1).sum())


def _window(rng: np.random.Generator, category: int) -> tuple[int, int]:
    if category in (CATEGORY_SCORED, CATEGORY_FOCAL):
        return 0, NUM_TOTAL_STEPS - 1
    if category == CATEGORY_UNSCORED and rng.random() < 0.25:
        return 0, NUM_TOTAL_STEPS - 1
    t0 = int(rng.integers(0, 90))
    t1 = min(NUM_TOTAL_STEPS - 1, t0 + int(rng.integers(10, 50)))
    return t0, t1


def av_track(
    net: RoadNetwork,
    focal_path: LanePath,
    focal_profile: LongitudinalProfile,
    focal_lane_at_current: int,
    rng: np.random.Generator,
) -> AgentTrack:
    """The AV's track (id ``AV``, vehicle, unscored, all 110 steps).

    Half of the time it follows the focal vehicle on its path with a 1.5-2.5 s headway;
    otherwise it drives its own random path from a lane near the focal vehicle.

    Args:
        net: the network.
        focal_path: the focal vehicle's path.
        focal_profile: the focal vehicle's progress.
        focal_lane_at_current: a lane near the focal vehicle at t=49.
        rng: random generator.

    Returns:
        The AV track.
    """
    if rng.random() < 0.7:
        headway = float(rng.uniform(1.5, 2.5))
        gap = 7.0 + headway * focal_profile.v
        kern = np.ones(15) / 15.0
        gap = np.convolve(np.pad(gap, 7, mode="edge"), kern, mode="valid")
        s_av = focal_profile.s - gap
        if s_av.min() > 1.0:
            xy, tan = focal_path.sample(s_av)
            st = states_from_motion(xy, tan, rng)
            return AgentTrack("AV", "vehicle", CATEGORY_UNSCORED, st)
    center = focal_path.sample(focal_profile.s[49:50])[0][0]
    near = net.lanes_near(center, 40.0, "VEHICLE") or [focal_lane_at_current]
    path = random_walk_path(net, near[int(rng.integers(len(near)))], rng, back_lanes=3)
    v = float(rng.uniform(3.0, 14.0))
    s0 = float(rng.uniform(0.0, max(1.0, path.length - v * 11.0 - 30.0)))
    prof = simulate_longitudinal(path, s0, v, v, accel=float(rng.uniform(1.0, 2.0)))
    xy, tan = path.sample(prof.s)
    return AgentTrack("AV", "vehicle", CATEGORY_UNSCORED, states_from_motion(xy, tan, rng))


def other_agents(
    net: RoadNetwork,
    center: NDArrayFloat64,
    rng: np.random.Generator,
    first_id: int,
    count: int,
) -> list[AgentTrack]:
    """``count`` other agents around ``center`` (vehicles, pedestrians, cyclists).

    Args:
        net: the network.
        center: (2,) the focal position at t=49.
        rng: random generator.
        first_id: the first numeric track id to use.
        count: number of agents.

    Returns:
        The tracks.
    """
    out: list[AgentTrack] = []
    vehicle_lanes = net.lanes_near(center, 30.0, "VEHICLE")
    bike_lanes = net.lanes_near(center, 30.0, "BIKE")
    for n in range(count):
        track_id = str(first_id + n * int(rng.integers(1, 40)) + n)
        u = rng.random()
        if u < 0.62 and vehicle_lanes:
            out.append(_vehicle(net, vehicle_lanes, rng, track_id))
        elif u < 0.75 and bike_lanes:
            out.append(_cyclist(net, bike_lanes, rng, track_id))
        else:
            out.append(_pedestrian(net, center, rng, track_id))
    return out


def _vehicle(
    net: RoadNetwork, lanes: list[int], rng: np.random.Generator, track_id: str
) -> AgentTrack:
    path = random_walk_path(net, lanes[int(rng.integers(len(lanes)))], rng)
    parked = rng.random() < 0.12
    v = 0.0 if parked else float(rng.uniform(2.0, 15.0))
    s0 = float(rng.uniform(0.0, max(1.0, path.length - v * 11.0 - 20.0)))
    stops: list[StopPoint] = []
    if not parked and rng.random() < 0.25:
        stops.append(
            StopPoint(s=s0 + v * float(rng.uniform(2.0, 8.0)), wait_s=float(rng.uniform(1.0, 5.0)))
        )
    prof = simulate_longitudinal(path, s0, v, v, stops, accel=float(rng.uniform(1.0, 2.5)))
    xy, tan = path.sample(prof.s)
    kind = "vehicle"
    u = rng.random()
    if u < 0.05:
        kind = "bus"
    elif u < 0.08:
        kind = "motorcyclist"
    category = CATEGORY_UNSCORED if parked else int(rng.choice([0, 1, 2], p=[0.5, 0.3, 0.2]))
    t0, t1 = _window(rng, category)
    st = states_from_motion(xy, tan, rng).window(t0, t1)
    return AgentTrack(track_id, kind, category, st)


def _cyclist(
    net: RoadNetwork, lanes: list[int], rng: np.random.Generator, track_id: str
) -> AgentTrack:
    path = random_walk_path(net, lanes[int(rng.integers(len(lanes)))], rng, min_length=150.0)
    v = float(rng.uniform(2.5, 7.0))
    s0 = float(rng.uniform(0.0, max(1.0, path.length - v * 11.0 - 10.0)))
    prof = simulate_longitudinal(path, s0, v, v, lateral_accel=1.5, accel=1.0)
    xy, tan = path.sample(prof.s)
    category = int(rng.choice([0, 1, 2], p=[0.5, 0.3, 0.2]))
    t0, t1 = _window(rng, category)
    st = states_from_motion(xy, tan, rng, pos_sigma=0.05, heading_sigma=0.03).window(t0, t1)
    return AgentTrack(track_id, "cyclist", category, st)


def _pedestrian(
    net: RoadNetwork, center: NDArrayFloat64, rng: np.random.Generator, track_id: str
) -> AgentTrack:
    road = net.roads[int(rng.integers(len(net.roads)))]
    d2 = ((road.axis - center) ** 2).sum(axis=1)
    i_mid = int(np.argmin(d2))
    i0, i1 = max(0, i_mid - 10), min(len(road.axis) - 1, i_mid + 10)
    side = 1.0 if rng.random() < 0.5 else -1.0
    edge = road.half_right if side > 0 else road.half_left
    walk = road.offset(side * (edge + float(rng.uniform(1.5, 3.0))), i0, i1)
    if rng.random() < 0.5:
        walk = walk[::-1]
    path = make_path([walk], [0], [False])
    v = float(rng.uniform(0.8, 1.6)) if rng.random() < 0.85 else 0.0
    s0 = float(rng.uniform(0.0, max(1.0, path.length - v * 11.0 - 3.0)))
    prof = simulate_longitudinal(path, s0, v, v, lateral_accel=0.5, accel=0.5, gain=1.0)
    xy, tan = path.sample(prof.s)
    category = int(rng.choice([0, 1, 2], p=[0.5, 0.35, 0.15]))
    t0, t1 = _window(rng, category)
    st = states_from_motion(xy, tan, rng, pos_sigma=0.06, heading_sigma=0.08).window(t0, t1)
    return AgentTrack(track_id, "pedestrian", category, st)


def clip_to_crop(track: AgentTrack, keep_pts: NDArrayFloat64, radius: float) -> AgentTrack | None:
    """Keep the longest run of steps (>= 10) a track spends near the map crop.

    Agents on random paths may drive far out of the cropped map; AV2 tracks are observed around
    the AV. A track that leaves the area keeps its longest contiguous run of steps within
    ``radius`` of the crop centres; a scored track that loses steps becomes unscored; a track
    with fewer than 10 such steps is None (dropped unless the scene needs it to keep two).
    """
    pos = track.states.positions
    d2 = ((pos[:, None, :] - keep_pts[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    inside = d2 <= radius**2
    if inside.all():
        return track
    best, start, run = (0, 0), None, 0
    for k, flag in enumerate([*inside.tolist(), False]):
        if flag and start is None:
            start = k
        if not flag and start is not None:
            if k - start > run:
                run, best = k - start, (start, k - 1)
            start = None
    if run < 10:
        return None
    steps = track.states.timesteps
    st = track.states.window(int(steps[best[0]]), int(steps[best[1]]))
    category = track.category
    if category == CATEGORY_SCORED and len(st.timesteps) < NUM_TOTAL_STEPS:
        category = CATEGORY_UNSCORED
    return AgentTrack(track.track_id, track.object_type, category, st)
