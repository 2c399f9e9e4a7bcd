"""The report's figures (matplotlib, Agg backend, imported lazily): PNG files.

- each scene type's served set in the actor frame (the paper's Figure 1);
- DAC (mean ± SE) against set size per method and cluster (the paper's Figure 3);
- LB.minADE (in-sample, ± its SE) against set size per method and cluster.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.core.constants import SCENE_TYPES
from trajset_ros.report.records import (
    IN_SAMPLE,
    BuildRecords,
    SetRecord,
    dac_label,
    dac_of,
    lb_of,
)
from trajset_ros.report.table_base import CLUSTER_TITLES
from trajset_ros.sets.registry import method_title


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: Path, dpi: float = 110) -> Path:
    """Write a figure as PNG atomically (no software tag: same figure, same bytes), close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    pyplot().close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def figure_served_sets(b: BuildRecords, path: Path) -> Path:
    """Each scene type's served set drawn in the actor frame (the paper's Figure 1)."""
    plt = pyplot()
    from matplotlib.collections import LineCollection

    fig, axes = plt.subplots(1, len(SCENE_TYPES), figsize=(5 * len(SCENE_TYPES), 5))
    for ax, scene_type in zip(np.atleast_1d(axes), SCENE_TYPES, strict=True):
        s = b.served[scene_type]
        traj = np.asarray(s.trajectories, dtype=np.float64)
        alpha = float(min(0.6, max(0.03, 60.0 / max(1, len(traj)))))
        ax.add_collection(
            LineCollection(list(traj), colors="tab:blue", linewidths=0.5, alpha=alpha)
        )
        ax.plot([0], [0], "r^", markersize=8)
        ax.set_title(f"{scene_type}: {s.name} (K={s.size})", fontsize=9)
        ax.set_xlabel("x (m, along heading at t=49)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        ax.grid(alpha=0.3)
    fig.suptitle("Served anchor sets in the actor frame")
    fig.tight_layout()
    return save_figure(fig, path)


def _figure_vs_size(
    b: BuildRecords,
    path: Path,
    value: Callable[[SetRecord], tuple[float, float] | None],
    ylabel: str,
    title: str,
) -> Path:
    """One panel per cluster: ``value`` (y, error bar) of each method against nominal size."""
    plt = pyplot()
    clusters = b.clusters()
    fig, axes = plt.subplots(1, len(clusters), figsize=(5 * len(clusters), 4), squeeze=False)
    for ax, c in zip(axes[0], clusters, strict=True):
        for m in b.methods():
            pts = []
            for k in b.sizes():
                r = b.get(c, m[0], k, m[1])
                v = value(r) if r is not None else None
                if v is not None:
                    pts.append((k, v[0], v[1]))
            if not pts:
                continue
            xs, ys, es = (np.array(t) for t in zip(*pts, strict=True))
            ax.errorbar(xs, ys, yerr=es, marker="o", capsize=3, label=method_title(*m))
        ax.set_title(CLUSTER_TITLES[c])
        ax.set_xlabel("set size (nominal k)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


def figure_dac_vs_size(b: BuildRecords, path: Path) -> Path:
    """DAC (mean ± SE) against set size per method and cluster (the paper's Figure 3)."""
    label = f"DAC {dac_label(b.has_holdout())} (↑)"
    return _figure_vs_size(b, path, dac_of, label, "DAC against set size")


def figure_lb_vs_size(b: BuildRecords, path: Path) -> Path:
    """LB.minADE against set size per method and cluster."""

    def v(r: SetRecord) -> tuple[float, float] | None:
        x = lb_of(r, split=IN_SAMPLE)
        return None if x is None else (x, lb_of(r, key="lb_min_ade_se", split=IN_SAMPLE) or 0.0)

    label = f"{IN_SAMPLE.label('LB. minADE')} (m, ↓)"
    return _figure_vs_size(b, path, v, label, "LB. minADE against set size")
