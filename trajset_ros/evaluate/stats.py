"""Groups of scored scenes and their means with seeded bootstrap 95% confidence intervals.

Groups: ``overall``, each ``scene_type`` (the serving core's), each ``speed_bin`` (speed at
t=49, bins :data:`SPEED_BIN_EDGES_MPS`). Per group and method:

- ``n``: scenes scored; ``n_empty``: scenes where the method served no anchor;
- ``k_mean``: mean kept count;
- ``min_ade`` / ``min_fde``: mean minADE_K / minFDE_K over the scenes with at least one anchor;
- ``miss_<d>m``: share of scenes with minFDE_K > d, an empty answer counting as a miss;
- ``future_compliant``: share of scenes whose true future lies in the drivable area.

Intervals are the 2.5 and 97.5 percentiles of :data:`BOOTSTRAP_RESAMPLES` resamples of the
group's scenes with replacement (percentile bootstrap), one resample set shared by every method
and metric of the group (paired), drawn from a seed derived from the run's seed and the group.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from trajset_ros.core.array_types import NDArrayFloat64
from trajset_ros.core.constants import SCENE_TYPES
from trajset_ros.evaluate.methods import METHODS
from trajset_ros.evaluate.scoring import NOT_AVAILABLE, SceneRecord
from trajset_ros.sets.clusters import DEFAULT_SPEED_EDGES_MPS

# The state clusters' default bins (one home: trajset_ros.sets.clusters).
SPEED_BIN_EDGES_MPS: Final[tuple[float, ...]] = (0.0, *DEFAULT_SPEED_EDGES_MPS, math.inf)
MISS_THRESHOLDS_M: Final[tuple[float, ...]] = (1.0, 2.0, 4.0)
BOOTSTRAP_RESAMPLES: Final[int] = 1000
CONFIDENCE: Final[float] = 0.95
_BLOCK_ELEMENTS: Final[int] = 4_000_000  # resample indices drawn per block (memory bound)

GROUP_OVERALL: Final[str] = "overall"
GROUP_SCENE_TYPE: Final[str] = "scene_type"
GROUP_SPEED: Final[str] = "speed_bin"
METRICS: Final[tuple[str, ...]] = (
    "min_ade",
    "min_fde",
    *(f"miss_{d:g}m" for d in MISS_THRESHOLDS_M),
)


def speed_bin_labels() -> list[str]:
    """Labels of the speed bins, e.g. ``0-1``, ``15+`` (m/s)."""
    e = SPEED_BIN_EDGES_MPS
    return [
        f"{e[i]:g}-{e[i + 1]:g}" if math.isfinite(e[i + 1]) else f"{e[i]:g}+"
        for i in range(len(e) - 1)
    ]


def speed_bin(speed: float) -> str:
    """The label of the bin holding ``speed`` (lower edge inclusive)."""
    i = int(np.searchsorted(np.asarray(SPEED_BIN_EDGES_MPS), speed, side="right")) - 1
    return speed_bin_labels()[min(max(i, 0), len(SPEED_BIN_EDGES_MPS) - 2)]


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
        group_kind: ``overall``, ``scene_type`` or ``speed_bin``.
        group: the group's label.
        method: the method.
        n: scenes scored where the method had a set.
        n_empty: scenes where it served nothing.
        k_mean: mean kept count.
        future_compliant: share of the group's scenes with a compliant true future.
        metrics: metric -> estimate (:data:`METRICS`).
    """

    group_kind: str
    group: str
    method: str
    n: int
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
            "n_empty": self.n_empty,
            "k_mean": self.k_mean,
            "future_compliant": self.future_compliant,
        }
        for name, e in self.metrics.items():
            row[name], row[f"{name}_lo"], row[f"{name}_hi"] = e.mean, e.lo, e.hi
        return row


@dataclass(frozen=True)
class ScoreArrays:
    """The records as arrays: (N, M) per metric, M = len(METHODS)."""

    k: npt.NDArray[np.int64]
    min_ade: NDArrayFloat64
    min_fde: NDArrayFloat64
    speed: NDArrayFloat64
    scene_type: npt.NDArray[np.str_]
    compliant: npt.NDArray[np.bool_]

    @classmethod
    def of(cls, records: Sequence[SceneRecord]) -> ScoreArrays:
        """Stack the records (N >= 0)."""
        m = len(METHODS)
        return cls(
            k=np.array([r.k for r in records], dtype=np.int64).reshape(-1, m),
            min_ade=np.array([r.min_ade for r in records], dtype=np.float64).reshape(-1, m),
            min_fde=np.array([r.min_fde for r in records], dtype=np.float64).reshape(-1, m),
            speed=np.array([r.speed for r in records], dtype=np.float64),
            scene_type=np.array([r.scene_type for r in records], dtype=np.str_),
            compliant=np.array([r.future_compliant for r in records], dtype=bool),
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
    alpha = 100.0 * (1.0 - CONFIDENCE) / 2.0
    finite = np.isfinite(boot).any(axis=0)
    lo_b = np.full(c, math.nan)
    hi_b = np.full(c, math.nan)
    if finite.any():
        q = np.nanpercentile(boot[:, finite], [alpha, 100.0 - alpha], axis=0)
        lo_b[finite], hi_b[finite] = q[0], q[1]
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
    mean, lo, hi = bootstrap_means(sums, counts, _seed(seed, f"{kind}/{label}"))
    m = len(METHODS)
    compliant = float(arrays.compliant[rows].mean()) if len(rows) else math.nan
    out: list[GroupRow] = []
    for j, method in enumerate(METHODS):
        n_has = int(has[:, j].sum())
        out.append(
            GroupRow(
                group_kind=kind,
                group=label,
                method=method,
                n=n_has,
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


def summarize(records: Sequence[SceneRecord], seed: int = 0) -> list[GroupRow]:
    """Every group's rows: overall, per scene type, per speed bin (empty groups left out)."""
    arrays = ScoreArrays.of(records)
    n = len(records)
    out = group_rows(arrays, np.arange(n), GROUP_OVERALL, GROUP_OVERALL, seed)
    for t in SCENE_TYPES:
        rows = np.flatnonzero(arrays.scene_type == t)
        if len(rows):
            out.extend(group_rows(arrays, rows, GROUP_SCENE_TYPE, t, seed))
    bins = np.array([speed_bin(s) for s in arrays.speed], dtype=np.str_)
    for label in speed_bin_labels():
        rows = np.flatnonzero(bins == label)
        if len(rows):
            out.extend(group_rows(arrays, rows, GROUP_SPEED, label, seed))
    return out
