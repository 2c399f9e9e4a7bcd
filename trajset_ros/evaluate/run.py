"""The evaluation run: the refusal rule, the scenes on a process pool, the summary.

Refusal rule (SPEC section 9): the manifest must record the scenes its build used
(``info.build.scenes``, :mod:`trajset_ros.sets.provenance`). A scene whose scenario id is among
them, or whose source sensor log is (windows of one log overlap in time), is in sample. Any
in-sample scene, or a manifest without the record, refuses the run with one line naming the
count and the first ids, unless ``allow_in_sample``: then the run goes on and every output is
marked ``in_sample`` (or ``unknown`` provenance).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, TypeVar

from trajset_ros.argoverse.scenarios import scenario_ids_of
from trajset_ros.core.errors import TrajsetError
from trajset_ros.core.process_pool import TaskRunner
from trajset_ros.evaluate.methods import method_sets
from trajset_ros.evaluate.scenes import KIND_AV2, SceneRef, SceneSkipError
from trajset_ros.evaluate.scoring import TIMED_PARTS, SceneRecord, ScoreSpec, scorer_for
from trajset_ros.evaluate.stats import GroupRow, summarize
from trajset_ros.serve.settings import ServiceSettings
from trajset_ros.sets.artifacts import Manifest, load_manifest
from trajset_ros.sets.clusters import ClusterScheme
from trajset_ros.sets.provenance import ProvenanceError, compare_settings, load_build_scenes

PROVENANCE_OUT: Final[str] = "out_of_sample"
PROVENANCE_IN: Final[str] = "in_sample"
PROVENANCE_UNKNOWN: Final[str] = "unknown"
FIRST_IDS_SHOWN: Final[int] = 3
CHUNK_SCENES: Final[int] = 4
S = TypeVar("S")


class EvaluationRefusedError(TrajsetError):
    """The run would be in sample (or its provenance unknown) without ``--allow-in-sample``."""


@dataclass(frozen=True)
class EvalConfig:
    """Options of one run.

    Attributes:
        manifest: the set folder's ``manifest.json`` (or the folder).
        settings: the serving core's settings (the node's defaults unless asked otherwise).
        seed: seed of the ``equal_count`` subsets and of the bootstrap.
        workers: worker processes (1: this process).
        allow_in_sample: run in-sample scenes anyway, marked.
        progress: draw a progress bar on stderr.
        keep_ids: keep each scene's served anchor ids (``--through-node``).
        map_cache: reuse a map's built state across the scenes of that map.
    """

    manifest: Path
    settings: ServiceSettings = field(default_factory=ServiceSettings)
    seed: int = 0
    workers: int = 1
    allow_in_sample: bool = False
    progress: bool = True
    keep_ids: bool = False
    map_cache: bool = True


@dataclass
class EvalResult:
    """What a run found.

    Attributes:
        records: one per scored scene, in input order.
        skipped: reason -> count of scenes not scored.
        skip_examples: reason -> the first skipped scene's message.
        provenance: status (``out_of_sample``, ``in_sample``, ``unknown``), counts, first ids.
        rows: the grouped summary (:func:`~trajset_ros.evaluate.stats.summarize`).
        set_names: method -> scene type -> set name.
        k_served: the served set size K per scene type.
        scenes_total: scenes named by the inputs.
        seconds: wall time of the run and summed time per part.
        scheme: the manifest's cluster scheme (its speed bins stratify the outputs).
    """

    records: list[SceneRecord]
    skipped: dict[str, int]
    skip_examples: dict[str, str]
    provenance: dict[str, Any]
    rows: list[GroupRow]
    set_names: dict[str, dict[str, str]]
    k_served: dict[str, int]
    scenes_total: int
    seconds: dict[str, float]
    scheme: ClusterScheme = field(default_factory=ClusterScheme)

    @property
    def in_sample(self) -> bool:
        """Whether the outputs must be marked (in sample, or provenance unknown)."""
        return bool(self.provenance["status"] != PROVENANCE_OUT)


def check_provenance(
    manifest: Manifest, refs: Sequence[SceneRef], allow: bool
) -> tuple[dict[str, Any], dict[str, str]]:
    """Apply the refusal rule (module docstring).

    Returns:
        The provenance summary, and scenario id -> overlap (``scenario_id`` / ``log_id``).

    Raises:
        EvaluationRefusedError: in-sample scenes or no record, without ``allow``.
    """
    where = manifest.root / "manifest.json"
    entry = (
        manifest.info.get("build", {}).get("scenes")
        if isinstance(manifest.info.get("build"), dict)
        else None
    )
    try:
        used = load_build_scenes(manifest.root, entry)
    except ProvenanceError as exc:
        if not allow:
            raise EvaluationRefusedError(
                f"{exc}; or pass --allow-in-sample to evaluate anyway (outputs marked "
                "'unknown provenance')"
            ) from None
        return {"status": PROVENANCE_UNKNOWN, "reason": str(exc), "overlapping": None}, {}
    overlap: dict[str, str] = {}
    for ref in refs:
        ids = (
            scenario_ids_of(ref.path, ref.scenario_id)
            if ref.kind == KIND_AV2
            else {ref.scenario_id}
        )
        why = used.overlap_ids(ids, ref.log_id)  # ids read from the data, not only the name
        if why is not None:
            overlap[ref.scenario_id] = why
    by = {w: sum(1 for v in overlap.values() if v == w) for w in ("scenario_id", "log_id")}
    first = list(overlap)[:FIRST_IDS_SHOWN]
    summary = {
        "status": PROVENANCE_IN if overlap else PROVENANCE_OUT,
        "overlapping": len(overlap),
        "by": by,
        "first": first,
        "build_scenarios": len(used.scenario_ids),
        "build_logs": len(used.log_ids),
    }
    if overlap and not allow:
        raise EvaluationRefusedError(
            f"{len(overlap)} of {len(refs)} scenes overlap the build of {where} "
            f"(by scenario id {by['scenario_id']}, by sensor log {by['log_id']}; first: "
            f"{', '.join(first)}): that is in-sample evaluation; evaluate on other scenes or "
            "pass --allow-in-sample (outputs marked in-sample)"
        )
    return summary, overlap


_Outcome = SceneRecord | tuple[str, str]


def _score_chunk(task: tuple[ScoreSpec, list[SceneRef]]) -> list[_Outcome]:
    """Score a few scenes in a worker (skips come back as (reason, message))."""
    spec, refs = task
    scorer = scorer_for(spec)
    out: list[_Outcome] = []
    for ref in refs:
        try:
            out.append(scorer.score(ref.load()))
        except SceneSkipError as exc:
            out.append((exc.reason, str(exc)))
    return out


def scene_chunks(
    spec: S, refs: Sequence[SceneRef], size: int = CHUNK_SCENES
) -> Iterator[tuple[int, tuple[S, list[SceneRef]]]]:
    """``(index, (spec, a few scenes))`` tasks for a worker pool, in input order."""
    for i in range(0, len(refs), size):
        yield i // size, (spec, list(refs[i : i + size]))


def _progress(total: int, enabled: bool) -> Any:
    from tqdm import tqdm

    tqdm.monitor_interval = 0  # no monitor thread (the pool forks)
    return tqdm(
        total=total,
        desc="trajset evaluate",
        unit="scene",
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
        mininterval=0.5,
    )


def evaluate_scenes(
    cfg: EvalConfig,
    refs: Sequence[SceneRef],
    on_record: Callable[[SceneRecord], None] | None = None,
) -> EvalResult:
    """Score every scene and summarize (see the module docstring for the refusal rule).

    Args:
        cfg: the options.
        refs: the scenes (duplicates of one path are scored once).
        on_record: called with each record as it arrives (e.g. to stream a CSV).

    Returns:
        The result.

    Raises:
        EvaluationRefusedError: the refusal rule.
        ArtifactError: an unreadable manifest.
        MethodSetsError: a set the methods need is missing.
    """
    t0 = time.perf_counter()
    unique = list({r.path: r for r in refs}.values())
    manifest = load_manifest(cfg.manifest)
    sets = method_sets(manifest)  # refuses missing sets before any scene is read
    provenance, overlap = check_provenance(manifest, unique, cfg.allow_in_sample)
    used = cfg.settings
    dac = {"enabled": used.dac_enabled, "resolution_m": used.raster_resolution_m}
    dac |= {"margin_m": used.dac_margin_m, "min_kept": used.dac_min_kept}
    dac |= {"off_road_unpruned": used.dac_off_road_unpruned, "own_radius_m": used.dac_own_radius_m}
    provenance["settings"] = compare_settings(
        manifest.info.get("build"), used.classifier.to_dict(), dac
    )
    if provenance["settings"]["differences"]:
        print(
            f"trajset evaluate: warning: settings differ from the build's ({manifest.root}): "
            + "; ".join(provenance["settings"]["differences"]),
            file=sys.stderr,
        )
    spec = ScoreSpec(
        manifest=str(manifest.root / "manifest.json"),
        settings=cfg.settings,
        seed=cfg.seed,
        keep_ids=cfg.keep_ids,
        map_cache=cfg.map_cache,
    )
    slots: list[list[_Outcome] | None] = [None] * ((len(unique) + CHUNK_SCENES - 1) // CHUNK_SCENES)
    bar = _progress(len(unique), cfg.progress)
    with TaskRunner(cfg.workers, preload=("trajset_ros.evaluate.run",)) as runner:
        for idx, outcomes in runner.run(_score_chunk, scene_chunks(spec, unique)):
            slots[idx] = outcomes
            if on_record is not None:
                for o in outcomes:
                    if isinstance(o, SceneRecord):
                        on_record(o)
            bar.update(len(outcomes))
    bar.close()
    records: list[SceneRecord] = []
    skipped: dict[str, int] = {}
    examples: dict[str, str] = {}
    parts = dict.fromkeys(TIMED_PARTS, 0.0)
    for chunk in slots:
        for o in chunk or ():
            if isinstance(o, SceneRecord):
                if o.scenario_id in overlap:
                    o = _marked(o, overlap[o.scenario_id])
                records.append(o)
                for part, s in o.seconds.items():
                    parts[part] += s
            else:
                skipped[o[0]] = skipped.get(o[0], 0) + 1
                examples.setdefault(o[0], o[1])
    rows = summarize(records, cfg.seed, manifest.scheme)
    parts["wall"] = time.perf_counter() - t0
    return EvalResult(
        records=records,
        skipped=dict(sorted(skipped.items())),
        skip_examples=examples,
        provenance=provenance,
        rows=rows,
        set_names=sets.names(),
        k_served={t: s.size for t, s in sets.served.items()},
        scenes_total=len(unique),
        seconds=parts,
        scheme=manifest.scheme,
    )


def _marked(record: SceneRecord, why: str) -> SceneRecord:
    from dataclasses import replace

    return replace(record, in_sample=why)
