"""Stage 4, ``write``: the set artifacts, the choice of served sets, and last the manifest.

Every file is written atomically (``trajset_ros.core.atomic_io``); the old manifest is removed
first and the new one written last, so a folder without a manifest is never taken for a build.
:func:`check_output_folder` refuses (or, with ``force``, clears) artifacts of another format.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.build.cache import cached_pool, read_json, sampled_set
from trajset_ros.build.config import BuildConfig, BuildError
from trajset_ros.build.progress import StageTimes, log, progress_bar
from trajset_ros.build.scan import SceneIndex
from trajset_ros.build.specs import SetSpec, sampler_params, set_seed
from trajset_ros.core.constants import CLUSTER_ALL, CLUSTER_OF_SCENE_TYPE, CLUSTERS
from trajset_ros.sets.artifacts import (
    FORMAT_VERSION,
    MANIFEST_NAME,
    SET_SUFFIX,
    TrajectorySet,
    save_set,
    write_manifest,
)
from trajset_ros.sets.registry import SERVE_PREFERENCE, TAU_SAMPLERS

SERVE_POLICY: Final[str] = (
    f"per cluster: the first of {', '.join(SERVE_PREFERENCE)} that was built, "
    "at the first tau given and the largest size built; a cluster without sets and the unknown "
    "scene type are served the set of the same sampler and size sampled from T_full ('all')"
)
_UNREADABLE: Final[object] = object()


def _npz_format_version(path: Path) -> Any:
    """The ``format_version`` in a set file's metadata (None if absent), or ``_UNREADABLE``."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            meta = json.loads(str(npz["metadata"]))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return _UNREADABLE
    return meta.get("format_version") if isinstance(meta, dict) else None


def _foreign_artifacts(out: Path) -> list[str]:
    problems: list[str] = []
    manifest = out / MANIFEST_NAME
    if manifest.exists():
        doc = read_json(manifest)
        version = doc.get("format_version") if isinstance(doc, dict) else None
        if version != FORMAT_VERSION:
            problems.append(f"{manifest.name}: format_version {version!r}")
    for p in sorted(out.glob(f"*{SET_SUFFIX}")):
        version = _npz_format_version(p)
        if version is _UNREADABLE:
            # Damaged (e.g. written by something killed midway): never served, since the
            # manifest's checksum fails; this build replaces or removes it.
            log(f"{p.name}: unreadable set file, will be replaced")
        elif version != FORMAT_VERSION:
            problems.append(f"{p.name}: format_version {version!r}")
    return problems


def check_output_folder(cfg: BuildConfig, cache: Path) -> None:
    """Refuse a folder of another format version unless ``force`` (then clear it).

    Raises:
        BuildError: the folder holds a manifest or set artifact of another format version.
    """
    out = cfg.out
    if not out.exists():
        return
    if not out.is_dir():
        raise BuildError(f"{out}: exists and is not a folder")
    problems = _foreign_artifacts(out)
    if not problems:
        return
    if not cfg.force:
        more = "" if len(problems) == 1 else f" and {len(problems) - 1} more"
        raise BuildError(
            f"{out}: holds artifacts of another format version ({problems[0]}{more}); "
            "use --force to replace them"
        )
    log(f"--force: removing {len(problems)} artifact(s) of another format version")
    (out / MANIFEST_NAME).unlink(missing_ok=True)
    for p in out.glob(f"*{SET_SUFFIX}"):
        p.unlink()
    shutil.rmtree(cache, ignore_errors=True)


def choose_served(cfg: BuildConfig, sampled: Mapping[str, SetSpec]) -> dict[str, str]:
    """The set served per scene type (see :data:`SERVE_POLICY`).

    Raises:
        BuildError: no set could be sampled from T_full.
    """
    by_cluster: dict[str, list[SetSpec]] = {c: [] for c in CLUSTERS}
    for spec in sampled.values():
        by_cluster[spec.cluster].append(spec)

    def pick(specs: list[SetSpec]) -> SetSpec | None:
        for sampler in SERVE_PREFERENCE:
            cands = [s for s in specs if s.sampler == sampler]
            if sampler in TAU_SAMPLERS:
                cands = [s for s in cands if s.tau == float(cfg.taus[0])]
            if cands:
                return max(cands, key=lambda s: s.size)
        return None

    chosen_all = pick(by_cluster[CLUSTER_ALL])
    if chosen_all is None:
        raise BuildError("no set could be sampled from T_full (all sizes larger than T_full?)")
    serve: dict[str, str] = {}
    for scene_type, cluster in CLUSTER_OF_SCENE_TYPE.items():
        chosen = pick(by_cluster[cluster])
        serve[scene_type] = (chosen if chosen is not None else chosen_all).name
    return serve


def _deterministic(info: dict[str, Any]) -> dict[str, Any]:
    """A sampler's info without wall times (artifacts must not depend on timing)."""
    return {
        k: v
        for k, v in info.items()
        if not (k == "seconds" or k.endswith("_seconds") or k in ("elapsed", "time"))
    }


def build_info(cfg: BuildConfig, source: dict[str, Any], skipped: Mapping[str, str]) -> Any:
    """The manifest's ``info``: the dataset, the build options, the serve policy."""
    return {
        "dataset": source,
        "build": {
            "sizes": cfg.set_sizes,
            "samplers": list(cfg.samplers),
            "taus": [float(t) for t in cfg.taus],
            "seed": int(cfg.seed),
            "dac_scenes": int(cfg.dac_scenes),
            "dac_resolution_m": float(cfg.dac_resolution_m),
            "covernet_eps_m": float(cfg.covernet_eps_m),
            "classifier": cfg.classifier.to_dict(),
        },
        "serve_policy": SERVE_POLICY,
        "skipped_sets": dict(skipped),
    }


def run_write(
    cfg: BuildConfig,
    times: StageTimes,
    index: SceneIndex,
    pools: Mapping[str, Path],
    sampled: Mapping[str, SetSpec],
    skipped: Mapping[str, str],
    metrics: Mapping[str, dict[str, Any]],
    sample_dir: Path,
) -> tuple[Path, dict[str, TrajectorySet], dict[str, str], dict[str, Any]]:
    """Stage 4: write the set artifacts and, last, the manifest (all atomic).

    Returns:
        The manifest path, the sets written, scene type -> served set, the scene counts.
    """
    serve = choose_served(cfg, sampled)
    out = cfg.out
    # A folder being rewritten has no manifest, so it is never taken for a finished build.
    (out / MANIFEST_NAME).unlink(missing_ok=True)
    counts = dict(index.counts)
    counts["clusters"] = {c: len(index.rows_of(c)) for c in CLUSTERS}
    source = {
        "dataset": "Argoverse 2 motion forecasting layout",
        "data_root": str(cfg.data_root),
        "scene_counts": counts,
    }
    classifier = cfg.classifier.to_dict()
    written: dict[str, TrajectorySet] = {}
    bar = progress_bar(len(sampled), "stage 4 write", "set", cfg.progress)
    for name, spec in sampled.items():
        path = sample_dir / f"{name}.npz"
        indices, info = sampled_set(path)
        traj = np.asarray(cached_pool(str(pools[spec.cluster]))[indices])
        params: dict[str, Any] = {"requested_size": spec.size, **sampler_params(cfg, spec)}
        if spec.tau is not None:
            params["tau"] = spec.tau
        meta = {
            "name": name,
            "cluster": spec.cluster,
            "sampler": spec.sampler,
            "params": params,
            "sampler_info": _deterministic(info),
            "seed": set_seed(cfg.seed, spec.cluster, spec.size),
            "base_seed": int(cfg.seed),
            "classifier": classifier,
            "source": source,
            "source_indices_sha256": hashlib.sha256(indices.tobytes()).hexdigest(),
            "metrics": metrics[name],
        }
        written[name] = save_set(out / f"{name}{SET_SUFFIX}", traj, meta)
        bar.update(1)
    bar.close()
    manifest = write_manifest(out, written, serve, build_info(cfg, source, skipped))
    listed = {f"{n}{SET_SUFFIX}" for n in written}
    for p in out.glob(f"*{SET_SUFFIX}"):
        if p.name not in listed:
            p.unlink()
    times.items["write"] = len(written)
    return manifest, written, serve, counts
