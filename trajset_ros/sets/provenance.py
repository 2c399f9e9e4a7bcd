"""Which scenes a build used: the record that keeps evaluation out of sample (SPEC 9).

A build writes ``scenes_used.json`` beside its manifest (the scenario id of every kept scene
and the sensor log of every converted window, since windows of one log overlap in time), and
the manifest names it with its sha256 under ``info.build.scenes``. ``trajset evaluate`` loads
it and refuses scenes that overlap, by scenario id or by log. The ids are read from the data,
not from file names (:meth:`BuildScenes.overlap_ids`: the parquet's own ``scenario_id``
column, a bag's ``custom_data``), so a build scene copied under a new name is still in sample.

:func:`compare_settings` records the classifier and DAC settings an evaluation used beside the
build's (``info.build`` of the manifest) and lists every field that differs.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.core.errors import TrajsetError
from trajset_ros.sets.artifacts import plain_file_name

SCENES_FILE: Final[str] = "scenes_used.json"
SCENES_FORMAT_VERSION: Final[int] = 1
OVERLAP_SCENARIO: Final[str] = "scenario_id"
OVERLAP_LOG: Final[str] = "log_id"


class ProvenanceError(TrajsetError):
    """A missing, damaged or mismatching ``scenes_used.json``; the message names the file."""


@dataclass(frozen=True)
class BuildScenes:
    """The scenes a build's sets were made from.

    Attributes:
        scenario_ids: every kept scene's scenario id.
        log_ids: the source logs of kept scenes converted from sensor logs.
    """

    scenario_ids: frozenset[str]
    log_ids: frozenset[str] = frozenset()

    @classmethod
    def of(cls, scenario_ids: Iterable[str], log_ids: Iterable[str | None] = ()) -> BuildScenes:
        """From iterables (None log ids, scenes not from a sensor log, are dropped)."""
        return cls(frozenset(scenario_ids), frozenset(x for x in log_ids if x))

    def overlap(self, scenario_id: str, log_id: str | None) -> str | None:
        """Why a scene is in sample: :data:`OVERLAP_SCENARIO`, :data:`OVERLAP_LOG`, or None."""
        return self.overlap_ids((scenario_id,), log_id)

    def overlap_ids(self, scenario_ids: Iterable[str], log_id: str | None) -> str | None:
        """:meth:`overlap` for a scene known by several ids (its name's, its content's)."""
        if not self.scenario_ids.isdisjoint(scenario_ids):
            return OVERLAP_SCENARIO
        if log_id is not None and log_id in self.log_ids:
            return OVERLAP_LOG
        return None


def compare_settings(
    build_info: Any, classifier: Mapping[str, Any], dac: Mapping[str, Any]
) -> dict[str, Any]:
    """The settings an evaluation used, the build's, and the fields that differ.

    Args:
        build_info: the manifest's ``info.build`` (``classifier``: the build's classifier
            fields; ``dac_resolution_m``: its DAC raster).
        classifier: the evaluation's classifier fields (``ClassifierSettings.to_dict()``).
        dac: the evaluation's DAC settings (``resolution_m``, ``margin_m``, ``min_kept``, ...).

    Returns:
        ``{"classifier": ..., "dac": ..., "build": {...}, "differences": [...]}``; each
        difference reads ``classifier.search_radius_m 50 (build 30)``. Fields the build did
        not record (the DAC margin: the builder's DAC is strict) are not compared.
    """
    build: Mapping[str, Any] = build_info if isinstance(build_info, Mapping) else {}
    recorded = build.get("classifier")
    built_cls: Mapping[str, Any] = recorded if isinstance(recorded, Mapping) else {}
    differences = [
        f"classifier.{k} {v!r} (build {built_cls[k]!r})"
        for k, v in sorted(classifier.items())
        if k in built_cls and built_cls[k] != v
    ]
    built_res = build.get("dac_resolution_m")
    if built_res is not None and "resolution_m" in dac and float(built_res) != dac["resolution_m"]:
        differences.append(f"dac.resolution_m {dac['resolution_m']!r} (build {built_res!r})")
    return {
        "classifier": dict(classifier),
        "dac": dict(dac),
        "build": {"classifier": dict(built_cls), "dac_resolution_m": built_res},
        "differences": differences,
    }


def write_build_scenes(root: Path, scenes: BuildScenes) -> dict[str, Any]:
    """Write ``root/scenes_used.json`` atomically.

    Args:
        root: the build's output folder.
        scenes: the scenes used.

    Returns:
        The manifest entry (``info.build.scenes``): file, sha256, and the counts.
    """
    doc = {
        "format_version": SCENES_FORMAT_VERSION,
        "scenario_ids": sorted(scenes.scenario_ids),
        "log_ids": sorted(scenes.log_ids),
    }
    data = (json.dumps(doc, separators=(",", ":")) + "\n").encode()
    atomic_write_bytes(root / SCENES_FILE, data)
    return {
        "file": SCENES_FILE,
        "sha256": hashlib.sha256(data).hexdigest(),
        "scenarios": len(scenes.scenario_ids),
        "logs": len(scenes.log_ids),
    }


def load_build_scenes(root: Path, entry: Any) -> BuildScenes:
    """Load and verify the scenes a build used.

    Args:
        root: the build's output folder (the manifest's folder).
        entry: the manifest's ``info.build.scenes`` (from :func:`write_build_scenes`).

    Raises:
        ProvenanceError: no entry (a build made before scenes were recorded), a missing or
            damaged file, a checksum or version mismatch.
    """
    if not isinstance(entry, dict) or not isinstance(entry.get("file"), str):
        raise ProvenanceError(
            f"{root}: the manifest does not record the scenes its build used "
            "(info.build.scenes); rebuild the sets to evaluate them out of sample"
        )
    name = entry["file"]
    if not plain_file_name(name):
        raise ProvenanceError(f"{root}: info.build.scenes.file {name!r} must be a plain file name")
    path = root / name
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ProvenanceError(f"{path}: cannot read the build's scene list: {exc}") from None
    if hashlib.sha256(data).hexdigest() != entry.get("sha256"):
        raise ProvenanceError(f"{path}: sha256 differs from the manifest (info.build.scenes)")
    try:
        doc = json.loads(data)
        if doc.get("format_version") != SCENES_FORMAT_VERSION:
            raise ProvenanceError(f"{path}: format_version {doc.get('format_version')!r}")
        return BuildScenes.of(
            (str(s) for s in doc["scenario_ids"]), (str(s) for s in doc["log_ids"])
        )
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ProvenanceError(f"{path}: malformed scene list: {exc}") from None
