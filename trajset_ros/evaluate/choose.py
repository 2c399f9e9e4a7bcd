"""``trajset choose``: the served sampler per cluster, chosen out of sample on tuning windows.

The builder serves per cluster the first sampler of a fixed rank (``SERVE_PREFERENCE``). This
step replaces that rank by a measurement (docs/evaluate.md, "Choosing the served sampler"):

1. candidates: every sampler (at each tau) with a set of exactly the served size K sampled
   from T_full; for a serve key, a candidate's set is its own cluster's set of that sampler and
   size, else its parent cluster's (recursively), as the builder's fallback;
2. every tuning window is answered by the serving core (the node's classifier and pruning
   rule), which names its serve key; each candidate's set of that key is placed at the window's
   t=49 pose, pruned by the same rule (``dac.prune``) and scored against the true future:
   minADE_K and a miss at 2 m (minFDE_K > 2 m, or nothing kept);
3. per serve key with at least ``min_windows`` tuning windows: the candidate of the lowest sum
   of its two ranks (minADE rank + miss@2m rank; ties share the lowest rank), ties broken by
   the lower minADE, then by the fixed rank; a key with fewer windows keeps the fixed rank;
4. the leader replaces the fixed rank's set only on evidence: its miss@2m no higher, and the
   95% interval of its paired minADE gain over the fixed rank's set (a bootstrap over tracks,
   ``evaluate.stats.bootstrap_means``) above zero; else the fixed rank stays.

The manifest is rewritten atomically: ``serve`` names the chosen sets, ``info.serve_choice``
records the protocol, the tuning data, each key's candidates with their figures and the
winner's margin, and the fixed-rank serve it replaced (the fallback, and the base of a re-run).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.core.atomic_io import write_json_atomic
from trajset_ros.core.constants import CLUSTER_ALL, CLUSTER_OF_SCENE_TYPE, SCENE_UNKNOWN
from trajset_ros.core.errors import TrajsetError
from trajset_ros.core.geometry import to_actor_frame
from trajset_ros.core.process_pool import TaskRunner
from trajset_ros.evaluate.methods import fixed_rank_serve, load_listed_set
from trajset_ros.evaluate.run import check_provenance, scene_chunks
from trajset_ros.evaluate.scenes import SKIP_REJECTED_PREFIX, SceneRef, SceneSkipError
from trajset_ros.evaluate.scoring import ScoreSpec, scorer_for
from trajset_ros.evaluate.stats import bootstrap_means
from trajset_ros.serve.settings import ServiceSettings
from trajset_ros.sets.artifacts import MANIFEST_NAME, Manifest, TrajectorySet, load_manifest
from trajset_ros.sets.metrics import ade, fde
from trajset_ros.sets.registry import SERVE_PREFERENCE

CHOICE_VERSION: Final[int] = 1
MISS_THRESHOLD_M: Final[float] = 2.0
DEFAULT_MIN_WINDOWS: Final[int] = 5
CHUNK_WINDOWS: Final[int] = 4
CHOICE_POLICY: Final[str] = (
    "per serve key: among the samplers with a set of the served size K (own cluster, else its "
    "parent's), the one of the lowest sum of its minADE rank and miss@2m rank on the tuning "
    "windows of that key, after the node's pruning (ties: lower minADE, then the fixed rank), "
    "when its miss@2m is no higher than the fixed rank's set's and the 95% track-bootstrap "
    "interval of its paired minADE gain over it lies above zero; else, and for a key with "
    "fewer than min_windows tuning windows, the fixed rank"
)


class ChooseError(TrajsetError):
    """The choice cannot be made (no candidates, no scored window); the message says why."""


@dataclass(frozen=True)
class Candidates:
    """The sets each candidate would serve.

    Attributes:
        size: the served size K.
        labels: candidate labels (``<sampler>[-tau<t>]``) in fixed-rank order.
        sets: label -> serve key -> set name.
    """

    size: int
    labels: tuple[str, ...]
    sets: dict[str, dict[str, str]]


@dataclass(frozen=True)
class ChooseSpec:
    """What a worker needs (picklable, hashable).

    Attributes:
        manifest: the manifest path.
        settings: the serving core's settings.
        table: per label, the (serve key, set name) pairs.
    """

    manifest: str
    settings: ServiceSettings
    table: tuple[tuple[str, tuple[tuple[str, str], ...]], ...]


@dataclass(frozen=True)
class WindowScore:
    """One tuning window scored with every candidate.

    Attributes:
        scenario_id: the window's id.
        unit: its track (``<log>/<track>``) or scenario id.
        key: the serve key the serving core chose.
        min_ade: (L,) minADE_K per candidate label (NaN: nothing kept).
        min_fde: (L,) minFDE_K per candidate label (NaN: nothing kept).
    """

    scenario_id: str
    unit: str
    key: str
    min_ade: np.ndarray
    min_fde: np.ndarray


def _label(name: str, cluster: str) -> str:
    """``<sampler>[-tau<t>]`` of a builder set name ``<cluster>-<label>-k<size>``."""
    return name[len(cluster) + 1 :].rpartition("-k")[0]


def _fixed_rank(label: str) -> tuple[int, str]:
    sampler = label.partition("-tau")[0]
    rank = SERVE_PREFERENCE.index(sampler) if sampler in SERVE_PREFERENCE else len(SERVE_PREFERENCE)
    return rank, label


def candidates(manifest: Manifest) -> Candidates:
    """Every sampler's sets of the served size K, per serve key (module docstring, step 1).

    Raises:
        ChooseError: no candidate with a T_full set of size K.
    """
    scheme = manifest.scheme
    serve = fixed_rank_serve(manifest)
    entry = manifest.sets[serve[SCENE_UNKNOWN]]  # the T_full set: the served size K
    size = int(entry.get("requested_size") or entry.get("size") or 0)

    def exact(name: str) -> bool:
        entry = manifest.sets.get(name)
        return entry is not None and entry.get("size") == size

    labels = sorted(
        {
            _label(n, CLUSTER_ALL)
            for n, e in manifest.sets.items()
            if e.get("cluster") == CLUSTER_ALL and n.endswith(f"-k{size}") and exact(n)
        },
        key=_fixed_rank,
    )
    if not labels:
        raise ChooseError(
            f"{manifest.root / MANIFEST_NAME}: no set of the served size k={size} sampled from "
            "T_full: nothing to choose from"
        )
    sets: dict[str, dict[str, str]] = {}
    for label in labels:
        per_key: dict[str, str] = {}
        for key in scheme.serve_keys:
            cluster: str | None = CLUSTER_OF_SCENE_TYPE.get(key, key)
            while cluster is not None and not exact(f"{cluster}-{label}-k{size}"):
                cluster = scheme.parent(cluster)
            per_key[key] = f"{cluster or CLUSTER_ALL}-{label}-k{size}"
        sets[label] = per_key
    return Candidates(size, tuple(labels), sets)


def _score_chunk(task: tuple[ChooseSpec, list[SceneRef]]) -> list[WindowScore | tuple[str, str]]:
    """Score a few tuning windows with every candidate (in a worker)."""
    spec, refs = task
    scorer = scorer_for(ScoreSpec(manifest=spec.manifest, settings=spec.settings))
    manifest = load_manifest(spec.manifest)
    loaded: dict[str, TrajectorySet] = {}
    table = {label: dict(pairs) for label, pairs in spec.table}
    out: list[WindowScore | tuple[str, str]] = []
    for ref in refs:
        try:
            scene = ref.load()
            state = scorer.map_state(scene)
            res = scorer.answer(scene, state)
        except SceneSkipError as exc:
            out.append((exc.reason, str(exc)))
            continue
        if not res.valid:
            out.append((f"{SKIP_REJECTED_PREFIX}{res.reason}", f"{scene.source}: {res.reason}"))
            continue
        key = scorer.sets.scheme.serve_key(res.scene_type, scene.speed)
        future = to_actor_frame(scene.future, scene.position, scene.yaw)
        n = len(table)
        a_min, f_min = np.full(n, math.nan), np.full(n, math.nan)
        for j, label in enumerate(table):
            s = load_listed_set(manifest, table[label][key], loaded)
            kept = scorer.kept_mask(state, s, scene)
            if kept.any():
                a_min[j] = float(np.asarray(ade(s.trajectories[kept], future)).min())
                f_min[j] = float(np.asarray(fde(s.trajectories[kept], future)).min())
        out.append(WindowScore(scene.scenario_id, scene.unit, key, a_min, f_min))
    return out


def _ranks(values: np.ndarray) -> np.ndarray:
    """Competition ranks (1 = lowest; equal values share the lowest rank)."""
    return np.array([1 + int((values < v - 1e-12).sum()) for v in values], dtype=np.int64)


def rank_key(
    scores: Sequence[WindowScore],
    labels: Sequence[str],
    min_windows: int,
    fixed_label: str | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """One serve key's candidates ranked on its windows (module docstring, steps 3-4).

    Args:
        scores: the key's windows.
        labels: candidate labels in fixed-rank order.
        min_windows: fewest windows to choose on.
        fixed_label: the fixed rank's candidate (None: no evidence test).
        seed: seed of the bootstrap over tracks.

    Returns:
        ``windows``, ``tracks``, ``figures`` (label -> ``min_ade``, ``miss_2m``, ``rank_ade``,
        ``rank_miss``, ``rank_sum``), ``leader`` (the best rank sum), ``evidence`` (its paired
        minADE gain over the fixed rank's set, m, with the 95% interval) and ``winner`` (None:
        too few windows, or the leader not better than the fixed rank on the evidence).
    """
    n = len(scores)
    doc: dict[str, Any] = {"windows": n, "tracks": len({s.unit for s in scores})}
    if n == 0:
        doc |= {"figures": {}, "winner": None}
        return doc
    a = np.stack([s.min_ade for s in scores])  # (n, L)
    f = np.stack([s.min_fde for s in scores])
    mean_ade = np.array([float(np.nanmean(c)) if np.isfinite(c).any() else math.inf for c in a.T])
    miss = (~(np.nan_to_num(f, nan=math.inf) <= MISS_THRESHOLD_M)).mean(axis=0)
    r_ade, r_miss = _ranks(mean_ade), _ranks(miss)
    total = r_ade + r_miss
    doc["figures"] = {
        label: {
            "min_ade": round(float(mean_ade[j]), 6),
            "miss_2m": round(float(miss[j]), 6),
            "rank_ade": int(r_ade[j]),
            "rank_miss": int(r_miss[j]),
            "rank_sum": int(total[j]),
        }
        for j, label in enumerate(labels)
    }
    order = sorted(range(len(labels)), key=lambda j: (int(total[j]), float(mean_ade[j]), j))
    lead = order[0]
    doc["leader"] = labels[lead]
    doc["evidence"] = None
    doc["winner"] = labels[lead] if n >= min_windows else None
    if doc["winner"] is not None and fixed_label in labels and labels[lead] != fixed_label:
        j0 = list(labels).index(str(fixed_label))
        ok = np.isfinite(a[:, lead]) & np.isfinite(a[:, j0])
        units = np.unique([s.unit for s in scores], return_inverse=True)[1]
        diff = a[ok, j0] - a[ok, lead]
        sums = np.bincount(units[ok], diff, minlength=units.max() + 1).astype(np.float64)
        counts = np.bincount(units[ok], minlength=units.max() + 1).astype(np.float64)
        mean, lo, hi = bootstrap_means(sums[:, None], counts[:, None], seed)
        doc["evidence"] = {
            "vs": str(fixed_label),
            "min_ade_gain_m": round(float(mean[0]), 6),
            "lo_m": round(float(lo[0]), 6),
            "hi_m": round(float(hi[0]), 6),
        }
        if not (lo[0] > 0.0 and miss[lead] <= miss[j0] + 1e-12):
            doc["winner"] = None
    return doc


def choose(
    manifest_path: Path,
    refs: Sequence[SceneRef],
    settings: ServiceSettings | None = None,
    workers: int = 1,
    min_windows: int = DEFAULT_MIN_WINDOWS,
    allow_in_sample: bool = False,
    write: bool = True,
    seed: int = 0,
    evidence: bool = True,
) -> dict[str, Any]:
    """Choose the served set per serve key on tuning windows; rewrite the manifest.

    Args:
        manifest_path: the set folder or its ``manifest.json``.
        refs: the tuning windows.
        settings: the serving core's settings (the node's defaults).
        workers: worker processes (1: this process).
        min_windows: fewest tuning windows of a key to choose on.
        allow_in_sample: go on when tuning windows overlap the build (marked).
        write: rewrite the manifest (False: only report).
        seed: seed of the bootstrap over tracks (step 4).
        evidence: apply step 4 (False: the leader wins, the ablation of docs/evaluate.md).

    Returns:
        The ``serve_choice`` record written to the manifest's ``info``.

    Raises:
        EvaluationRefusedError: tuning windows the build used, without ``allow_in_sample``.
        ChooseError: no candidate, or no window could be scored.
    """
    settings = settings or ServiceSettings()
    manifest = load_manifest(manifest_path)
    unique = list({r.path: r for r in refs}.values())
    provenance, _ = check_provenance(manifest, unique, allow_in_sample)
    cands = candidates(manifest)
    table = tuple((label, tuple(sorted(cands.sets[label].items()))) for label in cands.labels)
    spec = ChooseSpec(str(manifest.root / MANIFEST_NAME), settings, table)
    slots: dict[int, list[WindowScore | tuple[str, str]]] = {}
    with TaskRunner(workers, preload=("trajset_ros.evaluate.choose",)) as runner:
        for idx, outcome in runner.run(_score_chunk, scene_chunks(spec, unique, CHUNK_WINDOWS)):
            slots[idx] = outcome
    scores: list[WindowScore] = []
    skipped: dict[str, int] = {}
    for idx in sorted(slots):
        for o in slots[idx]:
            if isinstance(o, WindowScore):
                scores.append(o)
            else:
                skipped[o[0]] = skipped.get(o[0], 0) + 1
    if not scores:
        raise ChooseError(f"no tuning window could be scored (skipped: {skipped})")
    fixed = fixed_rank_serve(manifest)
    serve: dict[str, str] = {}
    by_key: dict[str, Any] = {}
    for key in manifest.scheme.serve_keys:
        fixed_label = _label(fixed[key], str(manifest.sets[fixed[key]].get("cluster")))
        mine = [s for s in scores if s.key == key]
        doc = rank_key(mine, cands.labels, min_windows, fixed_label if evidence else None, seed)
        winner = doc["winner"]
        if winner is None:
            serve[key] = fixed[key]
            doc["fallback"] = (
                f"{doc['windows']} tuning windows (< {min_windows}): the fixed rank"
                if doc["windows"] < min_windows
                else f"the leader {doc['leader']} is not better than the fixed rank's "
                f"{fixed_label} beyond the bootstrap interval (or misses more): the fixed rank"
            )
        else:
            serve[key] = cands.sets[winner][key]
            doc["fallback"] = None
            doc["margin"] = _margin(doc["figures"], winner, fixed_label)
        doc |= {"set": serve[key], "fixed_rank_set": fixed[key], "fixed_rank_label": fixed_label}
        by_key[key] = doc
    ids = sorted(s.scenario_id for s in scores)
    record = {
        "version": CHOICE_VERSION,
        "policy": CHOICE_POLICY,
        "size": cands.size,
        "candidates": list(cands.labels),
        "candidate_sets": cands.sets,
        "min_windows": int(min_windows),
        "seed": int(seed),
        "evidence_rule": bool(evidence),
        "miss_threshold_m": MISS_THRESHOLD_M,
        "tuning": {
            "windows": len(scores),
            "tracks": len({s.unit for s in scores}),
            "skipped": skipped,
            "scenario_ids_sha256": hashlib.sha256("\n".join(ids).encode()).hexdigest(),
            "provenance": provenance.get("status"),
        },
        "by_key": by_key,
        "fixed_rank_serve": fixed,
    }
    if write:
        _write(manifest, serve, record)
    return record


def _margin(figures: dict[str, Any], winner: str, fixed_label: str) -> dict[str, Any]:
    """The winner against the fixed-rank choice and against the runner-up."""
    w = figures[winner]
    others = [x for x in figures if x != winner]
    runner = min(
        others, key=lambda x: (figures[x]["rank_sum"], figures[x]["min_ade"]), default=None
    )

    def against(label: str | None) -> dict[str, Any] | None:
        if label is None or label not in figures:
            return None
        o = figures[label]
        gain = (o["min_ade"] - w["min_ade"]) / o["min_ade"] if o["min_ade"] > 0 else 0.0
        return {
            "label": label,
            "min_ade_gain_pct": round(100.0 * gain, 2),
            "miss_2m_diff_pt": round(100.0 * (w["miss_2m"] - o["miss_2m"]), 2),
        }

    return {"vs_fixed_rank": against(fixed_label), "vs_runner_up": against(runner)}


def _write(manifest: Manifest, serve: dict[str, str], record: dict[str, Any]) -> None:
    """Rewrite the manifest with the chosen serve and the record (atomic)."""
    import json

    path = manifest.root / MANIFEST_NAME
    doc = json.loads(path.read_bytes())
    doc["serve"] = dict(sorted(serve.items()))
    doc.setdefault("info", {})["serve_choice"] = record
    served_by = doc.get("clusters", {}).get("served_by")
    if isinstance(served_by, dict):
        for key, name in serve.items():
            cluster = CLUSTER_OF_SCENE_TYPE.get(key, key)
            if cluster in served_by:
                served_by[cluster] = {
                    **served_by[cluster],
                    "set": name,
                    "cluster": str(manifest.sets[name].get("cluster")),
                    "chosen_by": "tuning" if record["by_key"][key]["winner"] else "fixed_rank",
                }
    write_json_atomic(path, doc)
    load_manifest(path)  # the rewritten manifest reads back
