"""Picture of one served scene: the map, the focal track and the placed anchors (PNG).

Used by the demo and the README: drivable area in grey, vehicle lane centerlines (intersection
lanes in orange), bike lanes dashed, anchors kept after DAC pruning in blue and the pruned ones
in red, the observed history in black and the true future in green.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trajset_ros.argoverse.vector_map import VectorMap
from trajset_ros.core.array_types import NDArrayBool, NDArrayFloat


def plot_scene(
    vector_map: VectorMap,
    out_path: Path | str,
    *,
    anchors_map: NDArrayFloat | None = None,
    kept: NDArrayBool | None = None,
    history: NDArrayFloat | None = None,
    future: NDArrayFloat | None = None,
    title: str = "",
    max_anchors: int = 1500,
    view_radius_m: float = 70.0,
    seed: int = 0,
) -> Path:
    """Draw a scene and write it as PNG.

    Args:
        vector_map: the map.
        out_path: destination ``.png``.
        anchors_map: (K, 60, 2) anchors placed in the map frame.
        kept: (K,) DAC mask of the anchors (True: inside the drivable area).
        history: (H, 2) observed focal positions; the view centres on its last point.
        future: (60, 2) true focal future.
        title: figure title.
        max_anchors: draw at most this many anchors of each kind (seeded subsample).
        view_radius_m: half-width of the view around the focal position.
        seed: subsample seed.

    Returns:
        The written path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Polygon

    fig, ax = plt.subplots(figsize=(7.5, 7.5), dpi=110)
    for area in vector_map.drivable_areas:
        ax.add_patch(Polygon(area, closed=True, fc="0.88", ec="0.7", lw=0.5, zorder=0))
    groups: dict[str, list[NDArrayFloat]] = {"vehicle": [], "intersection": [], "bike": []}
    for lane in vector_map.lanes.values():
        key = "bike" if lane.lane_type == "BIKE" else "vehicle"
        groups["intersection" if lane.is_intersection and key == "vehicle" else key].append(
            lane.centerline
        )
    styles = {
        "vehicle": {"colors": "0.45", "linewidths": 0.8},
        "intersection": {"colors": "tab:orange", "linewidths": 0.9},
        "bike": {"colors": "tab:green", "linewidths": 0.5, "linestyles": "dashed"},
    }
    for key, lines in groups.items():
        if lines:
            ax.add_collection(LineCollection(lines, zorder=1, **styles[key]))
    rng = np.random.default_rng(seed)
    if anchors_map is not None:
        mask = np.ones(len(anchors_map), bool) if kept is None else np.asarray(kept, bool)
        for sel, color, label in ((~mask, "tab:red", "pruned"), (mask, "tab:blue", "kept")):
            idx = np.flatnonzero(sel)
            if len(idx) > max_anchors:
                idx = np.sort(rng.choice(idx, max_anchors, replace=False))
            if len(idx):
                ax.add_collection(
                    LineCollection(
                        list(anchors_map[idx]), colors=color, linewidths=0.4, alpha=0.25, zorder=2
                    )
                )
                ax.plot([], [], color=color, label=f"anchors {label} ({int(sel.sum())})")
    center = np.zeros(2)
    if history is not None:
        ax.plot(history[:, 0], history[:, 1], "k-", lw=2.0, zorder=3, label="observed")
        center = np.asarray(history[-1], dtype=np.float64)
        ax.plot(*center, "ko", ms=5, zorder=4)
    if future is not None:
        ax.plot(
            future[:, 0], future[:, 1], "-", color="tab:green", lw=2.0, zorder=3, label="future"
        )
    ax.set_xlim(center[0] - view_radius_m, center[0] + view_radius_m)
    ax.set_ylim(center[1] - view_radius_m, center[1] + view_radius_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (city frame)")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
