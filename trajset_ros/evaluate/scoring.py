"""One scene scored: the served, pruned set and every baseline against the true future.

For a method serving the anchors ``A`` (kept after DAC) of a set placed at the t=49 pose, and
the true future ``f`` (t=50..109):

- ``minADE_K = min_{a in A} ADE(a, f)`` and ``minFDE_K = min_{a in A} FDE(a, f)`` (ADE / FDE as
  av2's ``compute_ade`` / ``compute_fde``, :mod:`trajset_ros.sets.metrics`);
- a miss at threshold d when ``minFDE_K > d`` (d = 1, 2, 4 m), and always when ``A`` is empty.

ADE and FDE are invariant under the rigid placement ``xy = local @ R(yaw).T + p``, so they are
computed in the actor frame against ``f`` expressed there, once per set, over all K anchors;
each method then takes its minimum over its own kept rows. The kept rows come from the serving
core itself (:class:`~trajset_ros.serve.anchor_service.AnchorService`, what the node runs) and,
for the other sets, from the same DAC kernel at the same pose.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt

from trajset_ros.argoverse.focal import SKIP_BAD_MAP
from trajset_ros.classify.ground_truth import future_enters_intersection
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat32, NDArrayFloat64
from trajset_ros.core.constants import (
    NUM_FUTURE_STEPS,
    SAMPLE_RATE_HZ,
    SCENE_INTERSECTION,
    SCENE_NON_INTERSECTION,
)
from trajset_ros.core.geometry import to_actor_frame
from trajset_ros.dac.exact import polygons_contain
from trajset_ros.dac.pose_kernel import arc_lengths
from trajset_ros.dac.prune import prune, set_reach
from trajset_ros.evaluate.methods import (
    ALL_SCENES,
    CONSTANT_VELOCITY,
    COVERNET,
    EQUAL_COUNT,
    KMEANS,
    METHODS,
    ORACLE_TAG,
    SERVED,
    UNPRUNED,
    MethodSets,
    method_sets,
)
from trajset_ros.evaluate.scenes import SKIP_REJECTED_PREFIX, EvalScene, SceneSkipError
from trajset_ros.serve.anchor_service import AnchorService
from trajset_ros.serve.map_state import MapState
from trajset_ros.serve.query import TrackQuery
from trajset_ros.serve.result import AnchorResult
from trajset_ros.serve.settings import ServiceSettings
from trajset_ros.sets.artifacts import TrajectorySet, load_manifest
from trajset_ros.sets.metrics import ade, fde

NDArrayUInt32 = npt.NDArray[np.uint32]

NOT_AVAILABLE: Final[int] = -1  # k of a method that has no set for the scene (e.g. covernet)
METHOD_INDEX: Final[dict[str, int]] = {m: i for i, m in enumerate(METHODS)}
MAP_CACHE_SIZE: Final[int] = 4
TIMED_PARTS: Final[tuple[str, ...]] = ("map_load", "map_state", "answer", "scoring")


@dataclass(frozen=True)
class ScoreSpec:
    """What a worker needs to build its :class:`Scorer` (picklable).

    Attributes:
        manifest: the manifest path.
        settings: the serving core's settings (as the node's).
        seed: base seed of the ``equal_count`` subsets.
        keep_ids: keep the served anchor ids of every scene (``--through-node`` compares them).
        map_cache: reuse the built map state of the previous scenes of the same map (windows
            of one sensor log share their log's map); off, every scene builds its own.
    """

    manifest: str
    settings: ServiceSettings = field(default_factory=ServiceSettings)
    seed: int = 0
    keep_ids: bool = False
    map_cache: bool = True


@dataclass(frozen=True, eq=False)
class SceneRecord:
    """The score of one scene.

    Attributes:
        scenario_id: the scenario id.
        log_id: its source sensor log (None: an AV2 scenario).
        source: the file it came from.
        scene_type: the serving core's scene type.
        set_name: the served set.
        oracle_cluster: the true future's cluster (``intersection`` if it enters one, else
            ``non_intersection``; at the scene's speed bin for a ``state`` manifest).
        speed: speed at t=49, m/s.
        future_compliant: whether all 60 points of the true future lie in the drivable area.
        k: (M,) int kept count per method of :data:`METHODS` (-1: no set for this scene).
        min_ade: (M,) minADE_K per method (NaN: nothing served).
        min_fde: (M,) minFDE_K per method (NaN: nothing served).
        seconds: time per part of :data:`TIMED_PARTS`.
        anchor_ids: the served (kept) anchor ids, when asked for.
        in_sample: why the scene overlaps the build (None: out of sample).
        unit: the bootstrap unit: ``<log id>/<track id>`` for a sensor-log window (windows
            of one track overlap in time), else the scenario id.
        displacement_m: ``||f_109 - p_49||``, the distance the true future covers.
        on_drivable: whether the t=49 position lies in the strict drivable area.
        dac_mode: the case of the pruning rule that applied to the served answer
            (``trajset_ros.dac.modes``).
    """

    scenario_id: str
    log_id: str | None
    source: str
    scene_type: str
    set_name: str
    oracle_cluster: str
    speed: float
    future_compliant: bool
    k: npt.NDArray[np.int64]
    min_ade: NDArrayFloat64
    min_fde: NDArrayFloat64
    seconds: dict[str, float]
    anchor_ids: NDArrayUInt32 | None = None
    in_sample: str | None = None
    unit: str = ""
    displacement_m: float = math.nan
    on_drivable: bool = True
    dac_mode: str = ""


def equal_count_rows(
    seed: int, scenario_id: str, k_total: int, count: int
) -> npt.NDArray[np.int64]:
    """The ``equal_count`` subset: ``count`` rows of ``k_total``, seeded by the scene's id.

    The seed is a sha256 of the base seed and the scenario id (stable across runs and workers).
    """
    digest = hashlib.sha256(f"{int(seed)}/equal_count/{scenario_id}".encode()).digest()
    rng = np.random.default_rng(int.from_bytes(digest[:8], "little"))
    return np.sort(rng.choice(k_total, size=count, replace=False)).astype(np.int64)


def constant_velocity(position: NDArrayFloat64, velocity: NDArrayFloat64) -> NDArrayFloat64:
    """(60, 2) the t=49 state extrapolated at constant velocity, map frame (10 Hz)."""
    t = np.arange(1, NUM_FUTURE_STEPS + 1, dtype=np.float64) / SAMPLE_RATE_HZ
    out: NDArrayFloat64 = np.asarray(position, np.float64) + t[:, None] * np.asarray(
        velocity, np.float64
    )
    return out


def _minima(
    ade_all: NDArrayFloat64, fde_all: NDArrayFloat64, rows: npt.NDArray[np.intp] | NDArrayBool
) -> tuple[int, float, float]:
    sel_a, sel_f = ade_all[rows], fde_all[rows]
    if sel_a.size == 0:
        return 0, math.nan, math.nan
    return int(sel_a.size), float(sel_a.min()), float(sel_f.min())


class Scorer:
    """Scores scenes with one serving core (built once per process).

    Args:
        spec: the manifest and settings.

    Raises:
        ArtifactError: the manifest cannot be read.
        MethodSetsError: a set the methods need is missing.
    """

    def __init__(self, spec: ScoreSpec) -> None:
        self.spec = spec
        self.sets: MethodSets = method_sets(load_manifest(spec.manifest))
        self.service = AnchorService(self.sets.served, spec.settings, self.sets.scheme)
        self._arcs: dict[str, tuple[NDArrayFloat32, NDArrayFloat32]] = {}  # arcs, reach
        self._states: dict[str, MapState] = {}  # map_key -> built state (a few, LRU)

    def map_state(self, scene: EvalScene) -> MapState:
        """The built map state of a scene's map (cached by content when ``map_cache``)."""
        key = scene.map_key
        if self.spec.map_cache and key and key in self._states:
            self._states[key] = self._states.pop(key)  # most recent last
            return self._states[key]
        state = self.service.build_map_state(scene.vector_map)
        if self.spec.map_cache and key:
            self._states[key] = state
            while len(self._states) > MAP_CACHE_SIZE:
                self._states.pop(next(iter(self._states)))
        return state

    def _arc(self, s: TrajectorySet) -> tuple[NDArrayFloat32, NDArrayFloat32]:
        if s.name not in self._arcs:
            self._arcs[s.name] = (arc_lengths(s.trajectories), set_reach(s.trajectories))
        return self._arcs[s.name]

    def answer(self, scene: EvalScene, state: MapState) -> AnchorResult:
        """The serving core's answer for the scene's t=49 state (installs ``state``)."""
        self.service.install_map(state)
        return self.service.answer(
            TrackQuery(
                track_id=scene.track_id,
                frame_id=self.spec.settings.map_frame,
                stamp_ns=scene.stamp_ns,
                x=float(scene.position[0]),
                y=float(scene.position[1]),
                yaw=float(scene.yaw),
                speed=scene.speed,
            )
        )

    def kept_mask(self, state: MapState, s: TrajectorySet, scene: EvalScene) -> NDArrayBool:
        """(K,) the rows of ``s`` the node's pruning rule keeps at the scene's t=49 pose."""
        if state.area is None:
            return np.ones(s.size, dtype=bool)
        arcs, reach = self._arc(s)
        pruned = prune(  # pruned by the served set's rule
            state.area,
            s.trajectories,
            float(scene.position[0]),
            float(scene.position[1]),
            float(scene.yaw),
            arcs,
            self.spec.settings.prune_rule,
            reach,
        )
        mask = np.zeros(s.size, dtype=bool)
        mask[pruned.ids] = True
        return mask

    def score(self, scene: EvalScene) -> SceneRecord:
        """Score one scene with every method of :data:`METHODS`.

        Raises:
            SceneSkipError: ``bad_map`` (no drivable area) or ``rejected_<cause>`` (the serving core
                refused the t=49 state, e.g. ``off_map``).
        """
        from trajset_ros.serve.causes import MapRejectedError

        t0 = time.perf_counter()
        try:
            state = self.map_state(scene)
        except MapRejectedError as exc:
            raise SceneSkipError(SKIP_BAD_MAP, str(exc)) from None
        t1 = time.perf_counter()
        res = self.answer(scene, state)
        t2 = time.perf_counter()
        if not res.valid:
            raise SceneSkipError(
                f"{SKIP_REJECTED_PREFIX}{res.reason}",
                f"{scene.source}: the serving core refused the t=49 state ({res.reason})",
            )
        future_local = to_actor_frame(scene.future, scene.position, scene.yaw)
        n = len(METHODS)
        k = np.full(n, NOT_AVAILABLE, dtype=np.int64)
        min_ade = np.full(n, math.nan)
        min_fde = np.full(n, math.nan)
        per_set: dict[str, tuple[NDArrayFloat64, NDArrayFloat64]] = {}

        def errors(s: TrajectorySet) -> tuple[NDArrayFloat64, NDArrayFloat64]:
            if s.name not in per_set:
                per_set[s.name] = (
                    np.asarray(ade(s.trajectories, future_local), np.float64),
                    np.asarray(fde(s.trajectories, future_local), np.float64),
                )
            return per_set[s.name]

        def put(method: str, value: tuple[int, float, float]) -> None:
            i = METHOD_INDEX[method]
            k[i], min_ade[i], min_fde[i] = value

        scheme = self.sets.scheme
        key = scheme.serve_key(res.scene_type, scene.speed, res.maneuver)  # the service's pick
        served = self.sets.served[key]
        ea, ef = errors(served)
        kept = res.anchor_ids.astype(np.intp)
        put(SERVED, _minima(ea, ef, kept))
        put(UNPRUNED, _minima(ea, ef, np.arange(served.size)))
        put(
            EQUAL_COUNT,
            _minima(
                ea, ef, equal_count_rows(self.spec.seed, scene.scenario_id, served.size, kept.size)
            ),
        )
        masks: dict[str, NDArrayBool] = {served.name: np.zeros(served.size, bool)}
        masks[served.name][kept] = True

        def pruned(method: str, s: TrajectorySet) -> None:
            if s.name not in masks:
                masks[s.name] = self.kept_mask(state, s, scene)
            a, f = errors(s)
            put(method, _minima(a, f, masks[s.name]))

        pruned(ALL_SCENES, self.sets.all_scenes[key])
        enters = future_enters_intersection(scene.vector_map, scene.future)
        true_type = SCENE_INTERSECTION if enters else SCENE_NON_INTERSECTION
        true_maneuver = scheme.future_maneuver(future_local)  # the maneuver key's oracle
        oracle_cluster = scheme.cluster_of(true_type, scene.speed, true_maneuver)
        oracle_key = scheme.serve_key(true_type, scene.speed, true_maneuver)
        pruned(ORACLE_TAG, self.sets.oracle[oracle_key])
        cover = self.sets.covernet.get(key)
        if cover is not None:
            pruned(COVERNET, cover)
        peer = self.sets.kmeans.get(key)
        if peer is not None:
            pruned(KMEANS, peer)
        cv = constant_velocity(scene.position, scene.velocity)
        put(CONSTANT_VELOCITY, (1, float(ade(cv, scene.future)), float(fde(cv, scene.future))))
        compliant = (
            bool(state.area.contains(scene.future).all()) if state.area is not None else True
        )
        on_drivable = bool(polygons_contain(scene.vector_map.drivable_areas, scene.position))
        t3 = time.perf_counter()
        return SceneRecord(
            scenario_id=scene.scenario_id,
            log_id=scene.log_id,
            source=scene.source,
            scene_type=res.scene_type,
            set_name=served.name,
            oracle_cluster=oracle_cluster,
            speed=scene.speed,
            future_compliant=compliant,
            k=k,
            min_ade=min_ade,
            min_fde=min_fde,
            seconds={
                "map_load": scene.load_seconds,
                "map_state": t1 - t0,
                "answer": t2 - t1,
                "scoring": t3 - t2,
            },
            anchor_ids=res.anchor_ids.copy() if self.spec.keep_ids else None,
            unit=scene.unit,
            displacement_m=float(np.hypot(*(scene.future[-1] - scene.position))),
            on_drivable=on_drivable,
            dac_mode=res.dac_mode,
        )


_SCORERS: dict[tuple[ScoreSpec, tuple[int, int, int]], Scorer] = {}


def _manifest_stamp(path: str) -> tuple[int, int, int]:
    """(inode, size, mtime ns) of the manifest: a rewritten one (``trajset choose``) is new."""
    p = Path(path)
    try:
        st = (p / "manifest.json" if p.is_dir() else p).stat()
    except OSError:
        return (0, 0, 0)
    return (st.st_ino, st.st_size, st.st_mtime_ns)


def scorer_for(spec: ScoreSpec) -> Scorer:
    """The process's :class:`Scorer` of ``spec`` (built once, reused while the manifest stays)."""
    key = (spec, _manifest_stamp(spec.manifest))
    if key not in _SCORERS:
        _SCORERS.clear()
        _SCORERS[key] = Scorer(spec)
    return _SCORERS[key]
