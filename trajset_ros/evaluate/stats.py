"""Strata of scored scenes and their means with seeded track-bootstrap 95% intervals.

Strata (SPEC section 9): ``overall``; ``moving`` (``moving`` when the true future covers at
least :data:`~trajset_ros.argoverse.window_split.MOVING_DISPLACEMENT_M`, else ``standing``);
``drivable`` (``on`` / ``off``: the agent's t=49 position inside the strict drivable area);
each ``scene_type`` (the serving core's); each ``speed_bin`` (speed at t=49, the bins of the
manifest's cluster scheme: ``ClusterScheme.speed_bin``; a ``paper`` manifest, which has none,
is reported in the default bins); each ``dac_mode`` that applied to the served answer. Per
stratum and method:

- ``n``: scenes scored; ``n_empty``: scenes where the method served no anchor;
- ``k_mean``: mean kept count;
- ``min_ade`` / ``min_fde``: mean minADE_K / minFDE_K over the scenes with at least one anchor;
- ``miss_<d>m``: share of scenes with minFDE_K > d, an empty answer counting as a miss;
- ``future_compliant``: share of scenes whose true future lies in the drivable area.

Intervals: windows of one track overlap in time, so the bootstrap resamples *units* (a sensor
log's track, ``SceneRecord.unit``; an AV2 scenario is its own unit), never windows: the
2.5 and 97.5 percentiles of :data:`BOOTSTRAP_RESAMPLES` resamples of the stratum's units with
replacement, each mean the ratio of the resampled units' sums (a cluster bootstrap). One
resample set is shared by every method and metric of a stratum (paired), drawn from a seed
derived from the run's seed and the stratum.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from trajset_ros.argoverse.window_split import MOVING_DISPLACEMENT_M
from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.constants import SCENE_TYPES
from trajset_ros.core.summary import percentile_interval
from trajset_ros.dac.modes import DAC_MODES
from trajset_ros.evaluate.methods import METHODS
from trajset_ros.evaluate.scoring import NOT_AVAILABLE, SceneRecord
from trajset_ros.sets.clusters import ClusterScheme

MISS_THRESHOLDS_M: Final[tuple[float, ...]] = (1.0, 2.0, 4.0)
BOOTSTRAP_RESAMPLES: Final[int] = 1000
CONFIDENCE: Final[float] = 0.95
_BLOCK_ELEMENTS: Final[int] = 4_000_000  # resample indices drawn per block (memory bound)

GROUP_OVERALL: Final[str] = "overall"
GROUP_MOVING: Final[str] = "moving"
GROUP_DRIVABLE: Final[str] = "drivable"
GROUP_SCENE_TYPE: Final[str] = "scene_type"
GROUP_SPEED: Final[str] = "speed_bin"
GROUP_DAC_MODE: Final[str] = "dac_mode"
GROUP_KINDS: Final[tuple[str, ...]] = (
    GROUP_OVERALL,
    GROUP_MOVING,
    GROUP_DRIVABLE,
    GROUP_SCENE_TYPE,
    GROUP_SPEED,
    GROUP_DAC_MODE,
)
MOVING: Final[str] = "moving"
STANDING: Final[str] = "standing"
ON_DRIVABLE: Final[str] = "on"
OFF_DRIVABLE: Final[str] = "off"
METRICS: Final[tuple[str, ...]] = (
    "min_ade",
    "min_fde",
    *(f"miss_{d:g}m" for d in MISS_THRESHOLDS_M),
)


def report_scheme(scheme: ClusterScheme) -> ClusterScheme:
    """The scheme whose speed bins the strata use: the manifest's, or the default bins."""
    return scheme if scheme.speed_edges_mps else ClusterScheme()


def stratum_labels(records: Sequence[SceneRecord], scheme: ClusterScheme) -> dict[str, list[str]]:
    """Each record's label per stratum kind (``overall`` included), in record order."""
    bins = report_scheme(scheme)
    return {
        GROUP_OVERALL: [GROUP_OVERALL] * len(records),
        GROUP_MOVING: [
            MOVING if r.displacement_m >= MOVING_DISPLACEMENT_M else STANDING for r in records
        ],
        GROUP_DRIVABLE: [ON_DRIVABLE if r.on_drivable else OFF_DRIVABLE for r in records],
        GROUP_SCENE_TYPE: [r.scene_type for r in records],
        GROUP_SPEED: [bins.speed_bin(r.speed) or "nan" for r in records],
        GROUP_DAC_MODE: [r.dac_mode for r in records],
    }


def label_order(kind: str, scheme: ClusterScheme) -> tuple[str, ...]:
    """The labels of a stratum kind in report order."""
    return {
        GROUP_OVERALL: (GROUP_OVERALL,),
        GROUP_MOVING: (MOVING, STANDING),
        GROUP_DRIVABLE: (ON_DRIVABLE, OFF_DRIVABLE),
        GROUP_SCENE_TYPE: SCENE_TYPES,
        GROUP_SPEED: (*report_scheme(scheme).bin_labels, "nan"),
        GROUP_DAC_MODE: DAC_MODES,
    }[kind]


@dataclass(frozen=True)
class Estimate:
    """A mean and its bootstrap interval (NaN when the group has no value)."""

    mean: float
    lo: float
    hi: float


@dataclass(frozen=True)
class GroupRow:
    """One method in one group.

    Attributes:
        group_kind: one of :data:`GROUP_KINDS`.
        group: the group's label.
        method: the method.
        n: scenes scored where the method had a set.
        n_units: bootstrap units (tracks or scenarios) among those scenes.
        n_empty: scenes where it served nothing.
        k_mean: mean kept count.
        future_compliant: share of the group's scenes with a compliant true future.
        metrics: metric -> estimate (:data:`METRICS`).
    """

    group_kind: str
    group: str
    method: str
    n: int
    n_units: int
    n_empty: int
    k_mean: float
    future_compliant: float
    metrics: dict[str, Estimate]

    def flat(self) -> dict[str, Any]:
        """One CSV / JSON row."""
        row: dict[str, Any] = {
            "group_kind": self.group_kind,
            "group": self.group,
            "method": self.method,
            "n": self.n,
            "n_units": self.n_units,
            "n_empty": self.n_empty,
            "k_mean": self.k_mean,
            "future_compliant": self.future_compliant,
        }
        for name, e in self.metrics.items():
            row[name], row[f"{name}_lo"], row[f"{name}_hi"] = e.mean, e.lo, e.hi
        return row


@dataclass(frozen=True)
class ScoreArrays:
    """The records as arrays: (N, M) per metric, M = len(METHODS).

    ``unit`` (N,) is the index of each record's bootstrap unit.
    """

    k: npt.NDArray[np.int64]
    min_ade: NDArrayFloat64
    min_fde: NDArrayFloat64
    compliant: npt.NDArray[np.bool_]
    unit: npt.NDArray[np.intp]

    @classmethod
    def of(cls, records: Sequence[SceneRecord]) -> ScoreArrays:
        """Stack the records (N >= 0)."""
        m = len(METHODS)
        return cls(
            k=np.array([r.k for r in records], dtype=np.int64).reshape(-1, m),
            min_ade=np.array([r.min_ade for r in records], dtype=np.float64).reshape(-1, m),
            min_fde=np.array([r.min_fde for r in records], dtype=np.float64).reshape(-1, m),
            compliant=np.array([r.future_compliant for r in records], dtype=bool),
            unit=np.unique([r.unit for r in records], return_inverse=True)[1].astype(np.intp)
            if records
            else np.zeros(0, np.intp),
        )


def _seed(seed: int, label: str) -> int:
    digest = hashlib.sha256(f"{int(seed)}/bootstrap/{label}".encode()).digest()
    return int.from_bytes(digest[:8], "little")


def bootstrap_means(
    sums: NDArrayFloat64, counts: NDArrayFloat64, seed: int, resamples: int = BOOTSTRAP_RESAMPLES
) -> tuple[NDArrayFloat64, NDArrayFloat64, NDArrayFloat64]:
    """Ratio means ``sum(sums) / sum(counts)`` over scenes, with percentile intervals.

    Args:
        sums: (N, C) per-scene values (0 where a scene does not count).
        counts: (N, C) per-scene weights (1 where it counts, 0 where not).
        seed: the resampling seed.
        resamples: B.

    Returns:
        (C,) means, (C,) lower and (C,) upper bounds of the :data:`CONFIDENCE` interval (NaN
        where no scene counts).
    """
    n, c = sums.shape
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = sums.sum(axis=0) / counts.sum(axis=0)
    if n == 0:
        nan = np.full(c, math.nan)
        return mean, nan, nan.copy()
    rng = np.random.default_rng(seed)
    block = max(1, _BLOCK_ELEMENTS // n)
    boot = np.empty((resamples, c))
    for lo in range(0, resamples, block):
        hi = min(resamples, lo + block)
        idx = rng.integers(0, n, size=(hi - lo, n))
        # Resample weights: how often each scene is drawn, (b, n); then one matrix product.
        offsets = (np.arange(hi - lo) * n)[:, None]
        weights = np.bincount((idx + offsets).ravel(), minlength=(hi - lo) * n)
        w = weights.reshape(hi - lo, n).astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            boot[lo:hi] = (w @ sums) / (w @ counts)
    finite = np.isfinite(boot).any(axis=0)
    lo_b = np.full(c, math.nan)
    hi_b = np.full(c, math.nan)
    if finite.any():
        lo_b[finite], hi_b[finite] = percentile_interval(boot[:, finite], CONFIDENCE, axis=0)
    return mean, np.asarray(lo_b, np.float64), np.asarray(hi_b, np.float64)


def group_rows(
    arrays: ScoreArrays, rows: npt.NDArray[np.intp], kind: str, label: str, seed: int
) -> list[GroupRow]:
    """One :class:`GroupRow` per method for the scenes ``rows``."""
    k, ade, fde = arrays.k[rows], arrays.min_ade[rows], arrays.min_fde[rows]
    has = k != NOT_AVAILABLE  # (n, M): the method had a set for the scene
    nonempty = has & (k > 0)
    cols_s: list[NDArrayFloat64] = [np.where(nonempty, ade, 0.0), np.where(nonempty, fde, 0.0)]
    cols_c: list[NDArrayFloat64] = [nonempty.astype(float), nonempty.astype(float)]
    for d in MISS_THRESHOLDS_M:
        miss = has & (~nonempty | (fde > d))
        cols_s.append(miss.astype(float))
        cols_c.append(has.astype(float))
    sums = np.concatenate(cols_s, axis=1)
    counts = np.concatenate(cols_c, axis=1)
    # Sum the scenes of each unit (track): the bootstrap resamples units, not windows.
    units, inverse = np.unique(arrays.unit[rows], return_inverse=True)
    unit_sums = np.zeros((len(units), sums.shape[1]))
    unit_counts = np.zeros_like(unit_sums)
    np.add.at(unit_sums, inverse, sums)
    np.add.at(unit_counts, inverse, counts)
    mean, lo, hi = bootstrap_means(unit_sums, unit_counts, _seed(seed, f"{kind}/{label}"))
    m = len(METHODS)
    compliant = float(arrays.compliant[rows].mean()) if len(rows) else math.nan
    out: list[GroupRow] = []
    for j, method in enumerate(METHODS):
        n_has = int(has[:, j].sum())
        n_units = len(np.unique(arrays.unit[rows][has[:, j]]))
        out.append(
            GroupRow(
                group_kind=kind,
                group=label,
                method=method,
                n=n_has,
                n_units=n_units,
                n_empty=int((has[:, j] & ~nonempty[:, j]).sum()),
                k_mean=float(k[has[:, j], j].mean()) if n_has else math.nan,
                future_compliant=compliant,
                metrics={
                    name: Estimate(
                        float(mean[i * m + j]), float(lo[i * m + j]), float(hi[i * m + j])
                    )
                    for i, name in enumerate(METRICS)
                },
            )
        )
    return out


def summarize(
    records: Sequence[SceneRecord], seed: int = 0, scheme: ClusterScheme | None = None
) -> list[GroupRow]:
    """Every stratum's rows, in :data:`GROUP_KINDS` order (empty strata left out).

    Args:
        records: the scored scenes.
        seed: the run's seed.
        scheme: the manifest's cluster scheme (its speed bins; None: the default bins).
    """
    scheme = ClusterScheme() if scheme is None else scheme
    arrays = ScoreArrays.of(records)
    labels = {k: np.array(v, dtype=np.str_) for k, v in stratum_labels(records, scheme).items()}
    out: list[GroupRow] = []
    for kind in GROUP_KINDS:
        for label in label_order(kind, scheme):
            rows = np.flatnonzero(labels[kind] == label)
            if len(rows):
                out.extend(group_rows(arrays, rows, kind, label, seed))
    return out
