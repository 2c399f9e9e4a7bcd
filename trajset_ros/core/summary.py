"""Percentiles, in one place: the latency summary, bootstrap intervals and plain quantiles.

- :func:`latency_summary_ms`: p50 / p90 / p99 / max of latencies in milliseconds, what the
  node's diagnostics report (``ros/diagnostics.py``) and what the benches record;
- :func:`percentile_interval`: the central interval of resampled statistics (the bootstrap
  intervals of ``trajset evaluate`` and the real-window benches);
- :func:`quantiles`: plain percentiles of a sample (bench figures).

Nothing else in the package or the benches calls ``np.percentile`` (a test checks it).
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np

from trajset_ros.core.array_types import NDArrayFloat64

LATENCY_PERCENTILES: Final[tuple[float, ...]] = (50.0, 90.0, 99.0)
"""The latency percentiles reported (as ``p50``, ``p90``, ``p99``)."""


def latency_summary_ms(seconds: Any) -> dict[str, float]:
    """p50, p90, p99 and max of latencies, in milliseconds.

    Args:
        seconds: (N,) latencies in seconds.

    Returns:
        ``{"p50", "p90", "p99", "max"}`` in ms (floats, unrounded); empty when N is 0.
    """
    ms = np.asarray(seconds, dtype=np.float64).reshape(-1) * 1e3
    if ms.size == 0:
        return {}
    values = np.percentile(ms, LATENCY_PERCENTILES)
    out = {f"p{q:g}": float(v) for q, v in zip(LATENCY_PERCENTILES, values, strict=True)}
    out["max"] = float(ms.max())
    return out


def percentile_interval(
    samples: Any, confidence: float, axis: int | None = None
) -> tuple[Any, Any]:
    """The central ``confidence`` interval of resampled statistics (NaN samples left out).

    Args:
        samples: (B, ...) resampled statistics.
        confidence: e.g. 0.95 for the 2.5 and 97.5 percentiles.
        axis: the resample axis (None: all values).

    Returns:
        (lo, hi): floats for ``axis`` None, else arrays over the other axes.
    """
    alpha = 100.0 * (1.0 - confidence) / 2.0
    lo, hi = np.nanpercentile(samples, [alpha, 100.0 - alpha], axis=axis)
    return lo, hi


def quantiles(values: Any, percents: Any) -> NDArrayFloat64:
    """Plain percentiles of a sample (``percents`` in 0..100, one value each)."""
    out: NDArrayFloat64 = np.asarray(np.percentile(values, percents), dtype=np.float64)
    return out
