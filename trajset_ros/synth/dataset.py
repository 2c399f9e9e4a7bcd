"""Writing synthetic scenes in the AV2 dataset layout, one by one or as a dataset.

Files per scenario, under ``OUT/<scenario_id>/``: ``scenario_<id>.parquet`` (av2's serializer,
or the ``fast`` writer of :mod:`trajset_ros.argoverse.parquet`: the same bytes),
``log_map_archive_<id>.json`` (``VectorMap.to_json_dict()``) and the sidecar
``synth_meta_<id>.json`` (maneuver, ground truth ``enters_intersection`` and scene facts).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import orjson

from trajset_ros.argoverse.parquet import WRITER_AV2, WRITER_FAST, write_scenario_parquet
from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.core.errors import ArgumentError
from trajset_ros.core.process_pool import TaskRunner
from trajset_ros.synth.scene import SyntheticScene, generate_scene

WRITERS: Final[tuple[str, ...]] = (WRITER_AV2, WRITER_FAST)


@dataclass(frozen=True)
class WrittenScene:
    """Paths of one written scenario and its sidecar facts."""

    scenario_dir: Path
    parquet_path: Path
    map_path: Path
    meta_path: Path
    meta: dict[str, Any]


def write_scene(scene: SyntheticScene, out_root: Path, writer: str = "av2") -> WrittenScene:
    """Write a scene in the AV2 dataset layout (``OUT/<id>/...``).

    The parquet file is written by av2's ``serialize_argoverse_scenario_parquet`` (``writer=
    "av2"``) or column-wise (``writer="fast"``: the same bytes, several times faster; both
    :func:`~trajset_ros.argoverse.parquet.write_scenario_parquet`); the map by
    ``VectorMap.to_json_dict()`` (orjson, compact); the sidecar ``synth_meta_<id>.json``.

    Args:
        scene: the scene.
        out_root: dataset root.
        writer: ``av2`` or ``fast``.

    Returns:
        The written paths.

    Raises:
        ValueError: unknown writer.
    """
    if writer not in WRITERS:
        raise ArgumentError("writer", f"unknown writer {writer!r}; expected one of {WRITERS}")
    sid = scene.scenario_id
    d = out_root / sid
    d.mkdir(parents=True, exist_ok=True)
    pq = d / f"scenario_{sid}.parquet"
    mp = d / f"log_map_archive_{sid}.json"
    meta_p = d / f"synth_meta_{sid}.json"
    write_scenario_parquet(pq, scene.rows(), writer)
    # Atomic (a killed synth leaves no 0-byte map); no fsync: synthetic data can be remade.
    atomic_write_bytes(mp, orjson.dumps(scene.vector_map.to_json_dict()), fsync=False)
    meta = orjson.dumps(scene.meta, option=orjson.OPT_INDENT_2 | orjson.OPT_SORT_KEYS)
    atomic_write_bytes(meta_p, meta, fsync=False)
    return WrittenScene(d, pq, mp, meta_p, scene.meta)


def _work(args: tuple[int, int, str, str]) -> dict[str, Any]:
    seed, index, out, writer = args
    return write_scene(generate_scene(seed, index), Path(out), writer).meta


def generate_dataset(
    out_root: Path | str,
    num_scenes: int,
    seed: int,
    workers: int = 1,
    start_index: int = 0,
    writer: str = "av2",
) -> dict[str, Any]:
    """Write ``num_scenes`` synthetic scenarios under ``out_root``.

    Args:
        out_root: dataset root (created).
        num_scenes: number of scenes.
        seed: dataset seed.
        workers: processes (1: in this process).
        start_index: index of the first scene (to extend a dataset).
        writer: parquet writer, ``av2`` (av2's serializer) or ``fast`` (same bytes).

    Returns:
        Summary: counts per maneuver, map kind, placement and ground truth.
    """
    if num_scenes < 0:
        raise ArgumentError("num_scenes", f"must be >= 0, got {num_scenes}")
    if workers < 1:
        raise ArgumentError("workers", f"must be >= 1, got {workers}")
    if writer not in WRITERS:
        raise ArgumentError("writer", f"unknown writer {writer!r}; expected one of {WRITERS}")
    out = Path(out_root)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(seed, start_index + i, str(out), writer) for i in range(num_scenes)]
    metas: list[dict[str, Any]]
    if workers == 1 or num_scenes < 8:
        metas = [_work(j) for j in jobs]
    else:
        with TaskRunner(workers) as runner:
            metas = runner.map_ordered(_work, jobs)
    return summarize(metas)


def summarize(metas: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts of a list of sidecar documents."""
    return {
        "scenes": len(metas),
        "enters_intersection": sum(bool(m["enters_intersection"]) for m in metas),
        "maneuver": dict(sorted(Counter(m["maneuver"] for m in metas).items())),
        "map_kind": dict(sorted(Counter(m["map_kind"] for m in metas).items())),
        "placement": dict(sorted(Counter(m["placement"] for m in metas).items())),
    }
