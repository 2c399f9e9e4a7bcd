"""Assembling one synthetic AV2 motion-forecasting scene from ``(seed, index)``.

One scene = a road network (:mod:`trajset_ros.synth.junctions`), a focal vehicle with a
maneuver along a lane path (:mod:`trajset_ros.synth.focal_plan`), the AV and a few other agents
(:mod:`trajset_ros.synth.agents`), the map cropped around the AV and focal paths
(:mod:`trajset_ros.synth.map_crop`). A scene is a deterministic function of ``(seed, index)``
(its own ``numpy`` generator seeded with both), so datasets are byte-identical for a seed
whatever the number of workers. Its sidecar holds the SPEC section 3 ground truth
(:mod:`trajset_ros.classify.ground_truth`).
"""

from __future__ import annotations

import hashlib
import uuid
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from trajset_ros.argoverse.parquet import ScenarioRows, TrackRows
from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.classify.ground_truth import intersection_steps
from trajset_ros.core.constants import CURRENT_STEP, NUM_OBSERVED_STEPS, NUM_TOTAL_STEPS
from trajset_ros.synth.agents import (
    CATEGORY_FOCAL,
    AgentTrack,
    av_track,
    clip_to_crop,
    other_agents,
)
from trajset_ros.synth.focal_plan import plan_focal, weighted_choice
from trajset_ros.synth.junctions import build_network
from trajset_ros.synth.map_crop import crop_network
from trajset_ros.synth.motion import (
    states_from_motion,
)

GENERATOR_VERSION: Final[int] = 3


META_FORMAT: Final[str] = "trajset-synth-meta"


MAP_KIND_WEIGHTS: Final[dict[str, float]] = {
    "four_way": 0.35,
    "t_junction": 0.25,
    "straight_road": 0.15,
    "curved_road": 0.25,
}


CROP_RADIUS_M: Final[tuple[float, float]] = (30.0, 40.0)
"""Range of the crop radius around the focal and AV paths (whole lane segments are kept)."""


FOCAL_REGION_M: Final[tuple[float, float]] = (45.0, 55.0)
"""Range of the radius kept around the focal t=49 position (a standing focal vehicle still
gets an AV2-sized map: about 100 m across)."""


FOCAL_DRIFT_M: Final[tuple[float, float]] = (0.04, 0.2)
"""Range of the focal track's slow position drift (fit on the tuning windows' standing cars)."""


FOCAL_WANDER_M: Final[tuple[float, float]] = (0.1, 0.5)
"""Range of the moving focal vehicle's slow lateral offset from its lane path."""


START_TIMESTAMP_NS: Final[int] = 315_966_000_000_000_000  # 2020-01-06 (AV2 era), GPS ns


STEP_NS: Final[int] = 100_000_000


@dataclass(frozen=True)
class SyntheticScene:
    """A generated scenario before writing.

    Attributes:
        scenario_id: the scenario id (a UUID from seed and index).
        tracks: focal first, then the AV and the other agents.
        vector_map: the cropped map.
        city_name: AV2 city name.
        start_timestamp_ns: timestamp of step 0.
        meta: the sidecar document.
    """

    scenario_id: str
    tracks: list[AgentTrack]
    vector_map: VectorMap
    city_name: str
    start_timestamp_ns: int
    meta: dict[str, Any]

    @property
    def focal(self) -> AgentTrack:
        """The focal track."""
        return self.tracks[0]

    def rows(self) -> ScenarioRows:
        """The scenario table to write (:mod:`trajset_ros.argoverse.parquet`)."""
        return ScenarioRows(
            scenario_id=self.scenario_id,
            timestamps_ns=self.start_timestamp_ns
            + STEP_NS * np.arange(NUM_TOTAL_STEPS, dtype=np.int64),
            focal_track_id=self.focal.track_id,
            city_name=self.city_name,
            tracks=tuple(
                TrackRows(
                    track_id=t.track_id,
                    object_type=t.object_type,
                    category=t.category,
                    timesteps=t.states.timesteps.astype(np.int64),
                    positions=t.states.positions,
                    headings=t.states.headings,
                    velocities=t.states.velocities,
                )
                for t in self.tracks
            ),
        )


def scenario_uuid(seed: int, index: int) -> str:
    """Deterministic scenario id: a version-4-style UUID from sha256(seed, index)."""
    digest = hashlib.sha256(f"trajset-synth:{seed}:{index}".encode()).digest()
    return str(uuid.UUID(bytes=digest[:16], version=4))


def scene_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of scene ``index`` of dataset ``seed``."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, int(seed) >> 32, int(index)])


def generate_scene(seed: int, index: int) -> SyntheticScene:
    """Generate scene ``index`` of the synthetic dataset ``seed``.

    Args:
        seed: dataset seed.
        index: scene index.

    Returns:
        The scene (deterministic in ``(seed, index)``).
    """
    rng = scene_rng(seed, index)
    scenario_id = scenario_uuid(seed, index)
    kind = weighted_choice(rng, MAP_KIND_WEIGHTS)
    net = build_network(kind, rng)
    plan = plan_focal(net, rng)
    focal_states = states_from_motion(
        plan.xy,
        plan.tangent,
        rng,
        pos_sigma=float(rng.uniform(0.01, 0.04)),
        heading_sigma=float(rng.uniform(0.004, 0.015)),
        drift_sigma=float(rng.uniform(*FOCAL_DRIFT_M)),
        wander_sigma=float(rng.uniform(*FOCAL_WANDER_M)),
    )
    k49 = int(np.searchsorted(plan.path.s, plan.profile.s[CURRENT_STEP], side="right")) - 1
    lane_k = int(np.searchsorted(plan.path.lane_start_s, plan.path.s[max(k49, 0)], "right")) - 1
    lane_at_current = plan.path.lane_ids[max(lane_k, 0)]
    av = av_track(net, plan.path, plan.profile, lane_at_current, rng)
    focal_id = int(rng.integers(10_000, 900_000))
    n_others = int(rng.integers(2, 7))
    others = other_agents(net, focal_states.positions[CURRENT_STEP], rng, focal_id + 13, n_others)
    focal = AgentTrack(str(focal_id), "vehicle", CATEGORY_FOCAL, focal_states)
    # crop the map around the focal and AV paths
    keep_pts = np.vstack([focal_states.positions[::5], av.states.positions[::10]])
    radius = float(rng.uniform(*CROP_RADIUS_M))
    region = float(rng.uniform(*FOCAL_REGION_M))
    radii = np.full(len(keep_pts) + 1, radius)
    radii[-1] = region
    cropped = crop_network(net, np.vstack([keep_pts, focal_states.positions[CURRENT_STEP]]), radii)
    clipped = [clip_to_crop(t, keep_pts, radius + 15.0) for t in others]
    near = [t for t in clipped if t is not None]
    far = [o for o, c in zip(others, clipped, strict=True) if c is None]
    others = near + far[: max(0, 2 - len(near))]  # at least two other agents
    vmap = VectorMap(
        map_id=scenario_id,
        lanes=cropped.lanes,
        drivable_areas=cropped.drivable_areas,
        source=f"synth:{seed}:{index}",
        raw={"pedestrian_crossings": cropped.pedestrian_crossings},
    )
    future = focal_states.positions[NUM_OBSERVED_STEPS:]
    inside = intersection_steps(vmap, future)
    p49 = focal_states.positions[CURRENT_STEP]
    current_inside = bool(intersection_steps(vmap, p49[None, :])[0])
    span = plan.path.junction_span()
    s49 = float(plan.profile.s[CURRENT_STEP])
    meta: dict[str, Any] = {
        "format": META_FORMAT,
        "generator_version": GENERATOR_VERSION,
        "seed": int(seed),
        "index": int(index),
        "scenario_id": scenario_id,
        "focal_track_id": focal.track_id,
        "map_kind": kind,
        "placement": plan.placement,
        "maneuver": plan.maneuver,
        "junction_turn": plan.turn,
        "enters_intersection": bool(inside.any()),
        "first_intersection_step": (
            int(NUM_OBSERVED_STEPS + np.flatnonzero(inside)[0]) if inside.any() else None
        ),
        "in_intersection_at_current": current_inside,
        "junction_in_map": any(ln.is_intersection for ln in vmap.lanes.values()),
        "path_distance_to_junction_m": (None if span is None else round(span[0] - s49, 2)),
        "speed_at_current_mps": round(float(plan.profile.v[CURRENT_STEP]), 3),
        "max_speed_mps": round(float(plan.profile.v.max()), 3),
        "stopped_steps": plan.profile.stopped_steps,
        "lanes_per_direction": max(r.n_fwd for r in net.roads),
        "num_lanes": len(vmap.lanes),
        "num_intersection_lanes": sum(ln.is_intersection for ln in vmap.lanes.values()),
        "num_dangling_successors": len(vmap.dangling_successors()),
        "num_tracks": 2 + len(others),
        "city_name": net.city_name,
        "crop_radius_m": round(radius, 2),
    }
    start_ns = START_TIMESTAMP_NS + int(rng.integers(0, 10**15)) // STEP_NS * STEP_NS
    return SyntheticScene(
        scenario_id=scenario_id,
        tracks=[focal, av, *others],
        vector_map=vmap,
        city_name=net.city_name,
        start_timestamp_ns=start_ns,
        meta=meta,
    )
