"""What a build depends on: :class:`BuildConfig`, its defaults and its one validation."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.core.errors import ArgumentError, TrajsetError
from trajset_ros.dac.raster import DEFAULT_RESOLUTION_M
from trajset_ros.sets.clusters import DEFAULT_SCHEME, ClusterScheme
from trajset_ros.sets.registry import DEFAULT_SAMPLERS, SAMPLERS, SET_SIZES, TAU_SAMPLERS
from trajset_ros.sets.samplers import DEFAULT_COVER_EPS_M

DEFAULT_TAUS: Final[tuple[float, ...]] = (0.2, 0.5)
DEFAULT_DAC_SCENES: Final[int] = 200
DEFAULT_CHUNK_SIZE: Final[int] = 256
DEFAULT_WORKERS: Final[int] = 2
DEFAULT_HOLDOUT_SHARE: Final[float] = 0.2
DEFAULT_RANDOM_SEEDS: Final[int] = 1


class BuildError(TrajsetError):
    """A build that cannot start or go on (bad output folder, no scenes, bad option)."""


class BuildConfigError(ArgumentError, BuildError):
    """A :class:`BuildConfig` field out of range; ``field`` names it (the CLI names its flag)."""


@dataclass(frozen=True)
class BuildConfig:
    """Everything a build depends on; checked when it is made (:meth:`validate`).

    Attributes:
        data_root: AV2 motion-forecasting root (``**/scenario_*.parquet``).
        out: output folder for the set artifacts and manifest.
        sizes: set sizes k.
        samplers: sampler names (``trajset_ros.sets.registry.SAMPLERS``).
        taus: thresholds (m) for the samplers that take one (``random-threshold``, ``rids``).
        seed: base seed; each set's seed is derived from it, the cluster and the size.
        workers: processes of the local pool (1 = run in this process).
        dac_scenes: scenes sampled per cluster for DAC.
        dac_resolution_m: drivable-area raster cell size (boundary cells are exact).
        covernet_eps_m: epsilon of the CoverNet cover.
        kmeans_anchors: the ``kmeans`` sets' anchors: ``medoid`` (real futures, default) or
            ``centroid`` (docs/sets.md).
        chunk_size: scenarios per scan task.
        classifier: Algorithm 1 settings (SPEC 3), as the node takes them.
        holdout_share: share of each scene type's scenes kept out of sampling (0 = the
            paper's all-in-sample build).
        clusters: the cluster scheme (``speed``: speed bins, the default, ``DEFAULT_SCHEME``;
            ``state``: scene type x speed bin; ``ClusterScheme.paper()``: the paper's two
            clusters).
        random_seeds: seeds drawn per random-family set (``random``, ``random-threshold``,
            ``rids``); the one with the lowest in-sample LB.minADE is kept (the paper's
            Ran-Samp protocol).
        scheduler: Dask distributed scheduler address (None = local pool).
        force: replace an output folder of another format version.
        progress: draw progress bars on stderr.
    """

    data_root: Path
    out: Path
    sizes: tuple[int, ...] = SET_SIZES
    samplers: tuple[str, ...] = DEFAULT_SAMPLERS
    taus: tuple[float, ...] = DEFAULT_TAUS
    seed: int = 0
    workers: int = DEFAULT_WORKERS
    dac_scenes: int = DEFAULT_DAC_SCENES
    dac_resolution_m: float = DEFAULT_RESOLUTION_M
    covernet_eps_m: float = DEFAULT_COVER_EPS_M
    kmeans_anchors: str = "medoid"
    chunk_size: int = DEFAULT_CHUNK_SIZE
    classifier: ClassifierSettings = field(default_factory=ClassifierSettings)
    holdout_share: float = DEFAULT_HOLDOUT_SHARE
    random_seeds: int = DEFAULT_RANDOM_SEEDS
    clusters: ClusterScheme = field(default_factory=lambda: ClusterScheme.named(DEFAULT_SCHEME))
    scheduler: str | None = None
    force: bool = False
    progress: bool = True

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check the options (the one place they are checked).

        Raises:
            BuildError: an option out of range, an unknown sampler, a missing data root.
        """
        if not self.sizes or any(int(k) < 1 for k in self.sizes):
            raise BuildConfigError("sizes", f"positive integers needed, got {list(self.sizes)}")
        bad = [s for s in self.samplers if s not in SAMPLERS]
        if bad or not self.samplers:
            raise BuildConfigError("samplers", f"unknown {bad}; choose from {list(SAMPLERS)}")
        if any(not _positive(t) for t in self.taus):
            raise BuildConfigError("taus", f"positive thresholds needed, got {list(self.taus)}")
        if TAU_SAMPLERS & set(self.samplers) and not self.taus:
            raise BuildConfigError("taus", "random-threshold and rids need at least one threshold")
        if self.workers < 1:
            raise BuildConfigError("workers", f"at least 1, got {self.workers}")
        if self.dac_scenes < 0:
            raise BuildConfigError("dac_scenes", f"0 or more, got {self.dac_scenes}")
        if not _positive(self.dac_resolution_m):
            raise BuildConfigError(
                "dac_resolution_m", f"a cell size > 0 m, got {self.dac_resolution_m}"
            )
        if self.kmeans_anchors not in ("medoid", "centroid"):
            raise BuildConfigError(
                "kmeans_anchors", f"'medoid' or 'centroid', got {self.kmeans_anchors!r}"
            )
        if not _positive(self.covernet_eps_m):
            eps = self.covernet_eps_m
            raise BuildConfigError("covernet_eps_m", f"an epsilon > 0 m, got {eps}")
        if self.chunk_size < 1:
            raise BuildConfigError("chunk_size", f"at least 1, got {self.chunk_size}")
        share = self.holdout_share
        if not (isinstance(share, int | float) and math.isfinite(share) and 0.0 <= share < 1.0):
            raise BuildConfigError("holdout_share", f"a share in [0, 1), got {share}")
        if isinstance(self.random_seeds, bool) or not isinstance(self.random_seeds, int):
            raise BuildConfigError("random_seeds", f"an integer, got {self.random_seeds!r}")
        if self.random_seeds < 1:
            raise BuildConfigError("random_seeds", f"at least 1, got {self.random_seeds}")
        if not isinstance(self.classifier, ClassifierSettings):
            raise BuildError(f"classifier: ClassifierSettings needed, got {self.classifier!r}")
        if not isinstance(self.clusters, ClusterScheme):
            raise BuildError(f"clusters: ClusterScheme needed, got {self.clusters!r}")
        if not Path(self.data_root).is_dir():
            raise BuildError(f"{self.data_root}: data root is not a folder")

    @property
    def set_sizes(self) -> list[int]:
        """The distinct set sizes, ascending."""
        return sorted({int(k) for k in self.sizes})


def _positive(value: float) -> bool:
    return isinstance(value, int | float) and math.isfinite(value) and value > 0.0
