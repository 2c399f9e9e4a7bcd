"""The offline builder's run: AV2 scenes -> scene-specific anchor set artifacts (SPEC 4, 5, 8).

Four stages, each cached on disk under ``SETS_DIR/.trajset_build/`` (:mod:`.cache`) and reused
when its inputs are unchanged:

1. ``scan`` (:mod:`.scan`): every scenario checked, classified (Algorithm 1) and its focal
   future kept in the actor frame; output the scene index and T_full per cluster.
2. ``sample`` (:mod:`.sample`): one set per sampler, size, threshold and cluster.
3. ``evaluate`` (:mod:`.score_sets`): LB metrics and DAC of every set.
4. ``write`` (:mod:`.write`): one ``.npz`` artifact per set and, last, ``manifest.json``.

Everything that decides a result (the scene order, the seeds, the DAC scene sample) is derived
from the configuration alone, never from timing or worker order, so a run killed at any point
and started again ends with artifacts byte-identical to those of an uninterrupted run.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Final, TypeVar

from trajset_ros.build.cache import CACHE_DIR_NAME, open_cache
from trajset_ros.build.config import BuildConfig
from trajset_ros.build.outdir import (
    FIXED_FILES,
    OutputLock,
    WrittenFiles,
    check_output_folder,
    remove_stale_temp_files,
)
from trajset_ros.build.progress import StageTimes, log
from trajset_ros.build.sample import run_sample, sample_stage
from trajset_ros.build.sampling_pools import degenerate_warnings, split_pools
from trajset_ros.build.scan import SceneIndex, run_scan
from trajset_ros.build.score_sets import run_evaluate
from trajset_ros.build.specs import set_specs
from trajset_ros.build.write import run_write
from trajset_ros.core.atomic_io import write_json_atomic
from trajset_ros.core.constants import CLUSTERS
from trajset_ros.core.process_pool import TaskRunner
from trajset_ros.sets.artifacts import SET_SUFFIX, TrajectorySet

R = TypeVar("R")

# Modules the pool's fork server imports before it forks workers (see core.process_pool): those of
# the stage workers (scan_chunk, sample_task, metric_task, dac_task) and what they call.
POOL_PRELOAD: Final[tuple[str, ...]] = (
    "pyarrow.parquet",
    "trajset_ros.build.scan",
    "trajset_ros.build.sample",
    "trajset_ros.build.score_sets",
    "trajset_ros.argoverse.scenarios",
    "trajset_ros.classify.scene_type",
    "trajset_ros.classify.lane_graph",
    "trajset_ros.sets.samplers",
    "trajset_ros.sets.metrics",
    "trajset_ros.dac.exact",
    "trajset_ros.dac.pose_kernel",
)


@dataclass(frozen=True)
class BuildResult:
    """What a build produced.

    Attributes:
        manifest_path: the written ``manifest.json``.
        sets: set name -> set as written.
        serve: scene type -> served set name.
        counts: scene counts (found, kept, per scene type, skipped by reason, per cluster).
        skipped_sets: set name -> why it was not built.
        times: per-stage wall times of this run.
        warnings: the degenerate-size warnings (one line per cluster and size).
    """

    manifest_path: Path
    sets: dict[str, TrajectorySet]
    serve: dict[str, str]
    counts: dict[str, Any]
    skipped_sets: dict[str, str]
    times: StageTimes
    warnings: tuple[str, ...] = ()


class Builder:
    """Runs the four stages of one build (see the module docstring).

    Args:
        config: the build configuration (validated when it was made).
    """

    def __init__(self, config: BuildConfig) -> None:
        self.cfg = replace(
            config, data_root=Path(config.data_root).absolute(), out=Path(config.out).absolute()
        )
        self.out = self.cfg.out
        self.cache = self.out / CACHE_DIR_NAME
        self.times = StageTimes()

    def check_output_folder(self) -> WrittenFiles:
        """Refuse a folder this build cannot write safely, then remove stale temp files.

        See :func:`.outdir.check_output_folder`; call under the :class:`OutputLock`.

        Returns:
            The folder's record of the files builds wrote there.
        """
        written = WrittenFiles(self.out)
        to_write = [f"{s.name}{SET_SUFFIX}" for s in set_specs(self.cfg)]
        check_output_folder(self.out, written, to_write, self.cfg.force)
        remove_stale_temp_files(self.out, [*written.files, *FIXED_FILES, *to_write], self.cache)
        return written

    def stage_scan(self, runner: TaskRunner) -> tuple[SceneIndex, str]:
        """Stage 1 alone (the cache must be open); returns the index and the stage's key."""
        index, stage = run_scan(self.cfg, self.cache, self.times, runner)
        return index, stage.name

    def run(self) -> BuildResult:
        """Run (or resume) every stage and write the artifacts.

        Returns:
            What was written.
        """
        with OutputLock(self.out):
            return self._run_locked()

    def _run_locked(self) -> BuildResult:
        cfg, cache, times = self.cfg, self.cache, self.times
        written_files = self.check_output_folder()
        open_cache(cache)
        with TaskRunner(cfg.workers, cfg.scheduler, POOL_PRELOAD) as runner:
            index, scan_dir = self._timed("scan", lambda: run_scan(cfg, cache, times, runner))
            tfull = {c: scan_dir / f"tfull_{c}.npy" for c in CLUSTERS}
            sample_dir = sample_stage(cfg, cache, scan_dir.name)
            pools = split_pools(cfg, index, tfull, sample_dir)
            warnings = degenerate_warnings(cfg.set_sizes, pools.sizes)
            for line in warnings:
                log(line)
            sampled, skipped = self._timed(
                "sample", lambda: run_sample(cfg, times, runner, pools.sample, sample_dir)
            )
            metrics = self._timed(
                "evaluate",
                lambda: run_evaluate(cfg, cache, times, runner, index, pools, sampled, sample_dir),
            )
        manifest, written, serve, counts = self._timed(
            "write",
            lambda: run_write(
                cfg, times, index, pools, sampled, skipped, metrics, sample_dir, written_files
            ),
        )
        write_json_atomic(cache / "timings.json", asdict(times))
        return BuildResult(manifest, written, serve, counts, dict(skipped), times, tuple(warnings))

    def _timed(self, stage: str, fn: Callable[[], R]) -> R:
        t0 = time.perf_counter()
        log(f"stage {stage}: start")
        out = fn()
        self.times.seconds[stage] = time.perf_counter() - t0
        log(f"stage {stage}: done in {self.times.seconds[stage]:.2f} s")
        return out


def build(config: BuildConfig) -> BuildResult:
    """Run (or resume) a build.

    Args:
        config: the configuration.

    Returns:
        What was written.
    """
    return Builder(config).run()


def format_summary(result: BuildResult) -> str:
    """A short human summary: scenes, skipped by reason, sets, served sets, stage times."""
    c = result.counts
    lines = [
        f"scenarios found {c.get('found', 0)}, kept {c.get('kept', 0)}, "
        f"skipped {c.get('skipped', 0)}",
    ]
    for reason, n in c.get("skipped_by_reason", {}).items():
        lines.append(f"  skipped ({reason}): {n}")
    for t, n in c.get("by_scene_type", {}).items():
        lines.append(f"  {t}: {n}")
    lines.append(f"sets written {len(result.sets)}; not built {len(result.skipped_sets)}")
    for name, why in result.skipped_sets.items():
        lines.append(f"  not built {name}: {why}")
    for scene_type, name in sorted(result.serve.items()):
        lines.append(f"serve {scene_type}: {name}")
    for stage, sec in result.times.seconds.items():
        lines.append(f"time {stage}: {sec:.2f} s")
    lines.append(f"manifest: {result.manifest_path}")
    return "\n".join(lines)
