"""Displacement metrics of trajectory sets (SPEC section 4; the paper's LB.minADE equation).

- ``ade`` / ``fde`` are av2's ``compute_ade`` / ``compute_fde``: ADE(a, b) is the mean over the
  steps of the Euclidean distance, FDE the distance at the last step (t = 59).
- ``LB.minADE(T', Q) = (1/|Q|) sum_{q in Q} min_{t in T'} ADE(q, t)`` (the paper's lower bound,
  "LB.minADE" with Q the cluster's own T_full); computed exactly by :mod:`trajset_ros.sets.nearest`.
- ``LB.minFDE(T', Q) = (1/|Q|) sum_q min_t FDE(q, t)``: the min is taken independently of the
  ADE-nearest member, as av2's minFDE over K forecasts does.
- miss rate: the share of queries with ``min_t FDE(q, t) > 2 m`` (av2's
  ``compute_is_missed_prediction`` applied to the best member).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat, NDArrayFloat64
from trajset_ros.core.validation import TrajectoryArrayError, check_trajectories
from trajset_ros.sets.nearest import nearest_ade, nearest_fde

MISS_THRESHOLD_M: Final[float] = 2.0


@dataclass(frozen=True)
class SetMetrics:
    """Displacement metrics of a set over a query set (all exact).

    Attributes:
        lb_min_ade: mean over queries of the min ADE to the set (metres).
        lb_min_fde: mean over queries of the min FDE to the set (metres).
        miss_rate: share of queries whose min FDE exceeds ``miss_threshold_m``.
        num_queries: number of queries.
        set_size: number of set members.
        miss_threshold_m: the miss threshold used.
        lb_min_ade_se: standard error of ``lb_min_ade`` (sample std of the queries' min ADE /
            sqrt(Q); 0 for one query): the report's noise rule (claims within 2 SE are tied).
    """

    lb_min_ade: float
    lb_min_fde: float
    miss_rate: float
    num_queries: int
    set_size: int
    miss_threshold_m: float = MISS_THRESHOLD_M
    lb_min_ade_se: float = 0.0

    @classmethod
    def from_minima(
        cls,
        min_ade: NDArrayFloat64,
        min_fde: NDArrayFloat64,
        set_size: int,
        miss_threshold_m: float = MISS_THRESHOLD_M,
    ) -> SetMetrics:
        """The metrics from every query's min ADE and min FDE to the set.

        Args:
            min_ade: (Q,) ``min_t ADE(q, t)`` per query.
            min_fde: (Q,) ``min_t FDE(q, t)`` per query.
            set_size: K.
            miss_threshold_m: FDE above which a query counts as missed.

        Returns:
            The metrics (means over the Q queries).
        """
        return cls(
            lb_min_ade=float(min_ade.mean()),
            lb_min_fde=float(min_fde.mean()),
            miss_rate=float((min_fde > miss_threshold_m).mean()),
            num_queries=len(min_ade),
            set_size=set_size,
            miss_threshold_m=float(miss_threshold_m),
            lb_min_ade_se=float(min_ade.std(ddof=1) / np.sqrt(len(min_ade)))
            if len(min_ade) > 1
            else 0.0,
        )

    def to_dict(self) -> dict[str, float | int]:
        """The metrics as a JSON-serializable dict."""
        return asdict(self)


def ade(forecasted_trajectories: NDArrayFloat, gt_trajectory: NDArrayFloat) -> NDArrayFloat:
    """Average displacement error, as av2's ``compute_ade``.

    Args:
        forecasted_trajectories: (..., T, 2) trajectories.
        gt_trajectory: (T, 2) or broadcastable (..., T, 2) reference trajectories.

    Returns:
        (...) mean over the T steps of the Euclidean distance.
    """
    displacement_errors = np.linalg.norm(
        np.asarray(forecasted_trajectories) - np.asarray(gt_trajectory), axis=-1
    )
    out: NDArrayFloat = np.mean(displacement_errors, axis=-1)
    return out


def fde(forecasted_trajectories: NDArrayFloat, gt_trajectory: NDArrayFloat) -> NDArrayFloat:
    """Final displacement error, as av2's ``compute_fde``.

    Args:
        forecasted_trajectories: (..., T, 2) trajectories.
        gt_trajectory: (T, 2) or broadcastable (..., T, 2) reference trajectories.

    Returns:
        (...) Euclidean distance at the last step.
    """
    diff = (np.asarray(forecasted_trajectories) - np.asarray(gt_trajectory))[..., -1, :]
    out: NDArrayFloat = np.linalg.norm(diff, axis=-1)
    return out


def lb_min_ade(trajectory_set: NDArrayFloat, queries: NDArrayFloat) -> float:
    """LB.minADE of a set over a query set (the paper's equation; exact).

    Args:
        trajectory_set: (K, T, 2) set T' (K >= 1).
        queries: (Q, T, 2) queries, Q >= 1 (T_full of the cluster for "LB.minADE").

    Returns:
        Mean over queries of the min ADE to the set, metres.

    Raises:
        TrajectoryArrayError: empty inputs, wrong shapes or NaN values.
    """
    require_queries(queries)
    return float(nearest_ade(trajectory_set, queries).distance.mean())


def set_metrics(
    trajectory_set: NDArrayFloat,
    queries: NDArrayFloat,
    miss_threshold_m: float = MISS_THRESHOLD_M,
) -> SetMetrics:
    """LB.minADE, LB.minFDE and miss rate of a set over a query set (all exact).

    Args:
        trajectory_set: (K, T, 2) set T' (K >= 1).
        queries: (Q, T, 2) queries (Q >= 1).
        miss_threshold_m: FDE above which a query counts as missed (default 2 m).

    Returns:
        The metrics.

    Raises:
        TrajectoryArrayError: empty inputs, wrong shapes or NaN values.
    """
    min_ade, min_fde = query_minima(trajectory_set, queries)
    return SetMetrics.from_minima(min_ade, min_fde, len(trajectory_set), miss_threshold_m)


def query_minima(
    trajectory_set: NDArrayFloat, queries: NDArrayFloat
) -> tuple[NDArrayFloat64, NDArrayFloat64]:
    """Every query's min ADE and min FDE to a set (exact; the inner terms of LB.minADE).

    Args:
        trajectory_set: (K, T, 2) set T' (K >= 1).
        queries: (Q, T, 2) queries (Q >= 1).

    Returns:
        (Q,) min ADE and (Q,) min FDE per query. A query's minima do not depend on the
        other queries, so the metrics of any subset of queries are means over its rows.

    Raises:
        TrajectoryArrayError: empty inputs, wrong shapes or NaN values.
    """
    tset = check_trajectories("trajectory_set", trajectory_set)
    q = require_queries(queries, tset.shape[1])
    return nearest_ade(tset, q).distance, nearest_fde(tset, q).distance


def require_queries(queries: NDArrayFloat, num_steps: int | None = None) -> NDArrayFloat64:
    """Checked non-empty (Q, T, 2) queries as float64 (with T = ``num_steps`` if given)."""
    q = check_trajectories("queries", queries, num_steps=num_steps)
    if len(q) == 0:  # pragma: no cover - check_trajectories already refuses empty
        raise TrajectoryArrayError("queries: the query set is empty")
    return q
