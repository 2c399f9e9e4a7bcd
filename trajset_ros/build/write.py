"""Stage 4, ``write``: the set artifacts, the scenes used, the served sets, last the manifest.

Every file is written atomically (``trajset_ros.core.atomic_io``) and recorded as written
before it is (:class:`~trajset_ros.build.outdir.WrittenFiles`). The old manifest stays until
the new one replaces it in one rename; only then are the files earlier builds wrote and this
one did not removed. Files the builds did not write are never touched.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final

from trajset_ros.build.cache import sampled_set, set_trajectories
from trajset_ros.build.config import BuildConfig, BuildError
from trajset_ros.build.outdir import WrittenFiles
from trajset_ros.build.progress import StageTimes, log, progress_bar
from trajset_ros.build.sampling_pools import SplitPools
from trajset_ros.build.scan import SceneIndex
from trajset_ros.build.specs import SetSpec, sampler_params, set_seed
from trajset_ros.core.constants import CLUSTER_ALL, CLUSTER_OF_SCENE_TYPE, CLUSTERS
from trajset_ros.sets.artifacts import SET_SUFFIX, TrajectorySet, save_set, write_manifest
from trajset_ros.sets.provenance import SCENES_FILE, BuildScenes, write_build_scenes
from trajset_ros.sets.registry import SERVE_PREFERENCE, TAU_SAMPLERS

SERVE_POLICY: Final[str] = (
    f"per cluster: the first of {', '.join(SERVE_PREFERENCE)} that was built, "
    "at the first tau given and the largest size built; a cluster without sets and the unknown "
    "scene type are served the set of the same sampler and size sampled from T_full ('all'); "
    "a speed cluster without a set of its parent cluster's sampler, tau and size is served "
    "its parent's (recursively; recorded in the manifest's 'clusters.served_by')"
)


def choose_served(
    cfg: BuildConfig, sampled: Mapping[str, SetSpec], skipped: Mapping[str, str] | None = None
) -> tuple[dict[str, str], dict[str, dict[str, Any]]]:
    """The set served per serve key, and which cluster serves which (see :data:`SERVE_POLICY`).

    Args:
        cfg: the build configuration (its cluster scheme).
        sampled: the sets built.
        skipped: set name -> why it was not built (the reason of a fallback).

    Returns:
        Serve key (scene type or speed cluster) -> set name, and cluster -> ``{"set",
        "cluster"`` (the cluster whose set serves it), ``"fallback"`` (why not its own; None)``}``.

    Raises:
        BuildError: no set could be sampled from T_full.
    """
    scheme = cfg.clusters
    by_cluster: dict[str, list[SetSpec]] = {c: [] for c in scheme.clusters}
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
    chosen: dict[str, SetSpec] = {CLUSTER_ALL: chosen_all}
    served_by: dict[str, dict[str, Any]] = {
        CLUSTER_ALL: {"set": chosen_all.name, "cluster": CLUSTER_ALL, "fallback": None}
    }
    for c in scheme.clusters:  # parents before children: M_0 / M_1, then their speed bins
        parent = scheme.parent(c)
        if parent is None:
            continue
        up = chosen[parent]
        want = SetSpec(c, up.sampler, up.size, up.tau)
        # M_0 / M_1 pick by the serve preference; a speed cluster is served its own set only at
        # its parent's sampler, tau and size (equal K), else its parent's set
        own = pick(by_cluster[c]) if c in CLUSTERS else sampled.get(want.name)
        if own is not None:
            chosen[c], why = own, None
        else:
            chosen[c] = up
            why = (skipped or {}).get(want.name, f"no set {want.name} built")
        served_by[c] = {"set": chosen[c].name, "cluster": chosen[c].cluster, "fallback": why}
    serve = {t: chosen[c].name for t, c in CLUSTER_OF_SCENE_TYPE.items()}
    serve.update({c: chosen[c].name for c in scheme.speed_clusters})
    return serve, served_by


def _deterministic(info: dict[str, Any]) -> dict[str, Any]:
    """A sampler's info without wall times (artifacts must not depend on timing)."""
    return {
        k: v
        for k, v in info.items()
        if not (k == "seconds" or k.endswith("_seconds") or k in ("elapsed", "time"))
    }


def build_info(
    cfg: BuildConfig,
    source: dict[str, Any],
    skipped: Mapping[str, str],
    holdout: dict[str, Any],
    scenes: dict[str, Any],
) -> Any:
    """The manifest's ``info``: the dataset, the build options, the scenes used, the policy."""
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
            "random_seeds": int(cfg.random_seeds),
            "holdout": holdout,
            "scenes": scenes,
        },
        "serve_policy": SERVE_POLICY,
        "skipped_sets": dict(skipped),
    }


def run_write(
    cfg: BuildConfig,
    times: StageTimes,
    index: SceneIndex,
    pools: SplitPools,
    sampled: Mapping[str, SetSpec],
    skipped: Mapping[str, str],
    metrics: Mapping[str, dict[str, Any]],
    sample_dir: Path,
    written_files: WrittenFiles,
) -> tuple[Path, dict[str, TrajectorySet], dict[str, str], dict[str, Any]]:
    """Stage 4: write the set artifacts, the scenes used and, last, the manifest (all atomic).

    Returns:
        The manifest path, the sets written, serve key -> served set, the scene counts.
    """
    serve, served_by = choose_served(cfg, sampled, skipped)
    out = cfg.out
    files = [f"{n}{SET_SUFFIX}" for n in sampled]
    written_files.record([*files, SCENES_FILE])
    counts = dict(index.counts)
    counts["clusters"] = {c: len(index.rows_of(c, cfg.clusters)) for c in cfg.clusters.clusters}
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
        traj = set_trajectories(str(pools.sample[spec.cluster]), path)
        params: dict[str, Any] = {"requested_size": spec.size, **sampler_params(cfg, spec)}
        if spec.tau is not None:
            params["tau"] = spec.tau
        protocol = dict(info.pop("protocol", {"random_seeds": 1}))
        meta = {
            "name": name,
            "cluster": spec.cluster,
            "sampler": spec.sampler,
            "params": params,
            "requested_size": spec.size,
            "pool_size": pools.sizes[spec.cluster],
            "protocol": protocol,
            "sampler_info": _deterministic(info),
            "seed": int(protocol.get("chosen_seed", set_seed(cfg.seed, spec.cluster, spec.size))),
            "base_seed": int(cfg.seed),
            "classifier": classifier,
            "source": source,
            "source_indices_sha256": hashlib.sha256(indices.tobytes()).hexdigest(),
            "metrics": metrics[name],
        }
        written[name] = save_set(out / f"{name}{SET_SUFFIX}", traj, meta)
        bar.update(1)
    bar.close()
    held = pools.held_out
    in_sample = [i for i in range(len(index.scenario_id)) if not held[i]]
    scenes = write_build_scenes(
        out,
        BuildScenes.of(
            (index.scenario_id[i] for i in in_sample), (index.log_id[i] for i in in_sample)
        ),
    )
    holdout = {
        "share": float(cfg.holdout_share),
        "seed": int(cfg.seed),
        "scenes": int(held.sum()),
        "by_cluster": {c: pools.holdout_sizes[c] for c in cfg.clusters.clusters},
    }
    info_doc = build_info(cfg, source, skipped, holdout, scenes)
    clusters = {**cfg.clusters.to_dict(), "served_by": served_by}
    manifest = write_manifest(out, written, serve, info_doc, clusters)
    removed = written_files.keep_only([*files, SCENES_FILE])
    if removed:
        log(f"removed {len(removed)} file(s) an earlier build wrote and this one did not")
    times.items["write"] = len(written)
    return manifest, written, serve, counts
