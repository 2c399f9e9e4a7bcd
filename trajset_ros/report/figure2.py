"""The paper's Figure 2: Algorithm 1's steps drawn on one real scene (PNG).

The drivable area (grey), the lane graph (every actor lane's centerline, a node at its middle
and an edge to each successor), the candidate lanes within the search radius and heading
threshold (Algorithm 1, line 5, blue), the source lane (line 6, green), the goal lanes
reachable from it by DFS (lines 7-8, orange; intersection lanes hatched darker) and the tag
(lines 9-10) in the title, with the focal track's observed history and its pose at t=49.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Final

import numpy as np

from trajset_ros.av2.scan import read_scenario
from trajset_ros.av2.scenarios import ScenarioFiles
from trajset_ros.av2.vector_map import VectorMap
from trajset_ros.classify.lane_graph import LaneGraph, get_lane_graph
from trajset_ros.classify.scene_type import SceneResult, classify_scene
from trajset_ros.classify.settings import ClassifierSettings
from trajset_ros.core.array_types import NDArrayFloat
from trajset_ros.core.constants import CURRENT_STEP
from trajset_ros.core.errors import TrajsetError
from trajset_ros.report.figures import pyplot, save_figure

# Space around the drawn lanes and the focal pose, metres.
VIEW_MARGIN_M: Final[float] = 12.0
# The smallest half-width of the view, metres.
MIN_VIEW_HALF_M: Final[float] = 25.0


class PlotError(TrajsetError):
    """A scenario that cannot be drawn (unreadable files, no focal track)."""


def _midpoint(line: NDArrayFloat) -> NDArrayFloat:
    """The point halfway along a polyline (by arc length)."""
    seg = np.hypot(*np.diff(line, axis=0).T)
    if len(seg) == 0 or seg.sum() == 0.0:
        return np.asarray(line[0], dtype=np.float64)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    half = s[-1] / 2.0
    return np.array([np.interp(half, s, line[:, 0]), np.interp(half, s, line[:, 1])])


def plot_classification(
    vector_map: VectorMap,
    graph: LaneGraph,
    result: SceneResult,
    position: NDArrayFloat,
    heading: float,
    out_path: Path | str,
    *,
    search_radius_m: float,
    history: NDArrayFloat | None = None,
    title: str = "",
) -> Path:
    """Draw Algorithm 1 on one focal pose and write it as PNG (module docstring).

    Args:
        vector_map: the scene's map.
        graph: its lane graph.
        result: Algorithm 1's result for the pose.
        position: (2,) focal position at t=49 in the map frame.
        heading: focal heading at t=49 in radians.
        out_path: destination ``.png``.
        search_radius_m: the candidate search radius (drawn as a circle).
        history: (H, 2) observed focal positions.
        title: first title line (the tag line follows).

    Returns:
        The written path.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, FancyArrowPatch, Polygon

    lanes = vector_map.lanes
    graph_ids = [int(i) for i in graph.lane_ids]
    cand = [c.lane_id for c in result.candidates]
    goals = [g for g in result.goal_lanes if g != result.source_lane]
    fig, ax = pyplot().subplots(figsize=(8.0, 8.0), dpi=120)
    for area in vector_map.drivable_areas:
        ax.add_patch(Polygon(area, closed=True, fc="0.90", ec="0.75", lw=0.6, zorder=0))
    ax.add_collection(
        LineCollection(
            [lanes[i].centerline for i in graph_ids], colors="0.55", linewidths=0.7, zorder=1
        )
    )
    mids = {i: _midpoint(lanes[i].centerline) for i in graph_ids}
    for a, b in graph.graph.edges():
        if a in mids and b in mids:
            ax.add_patch(
                FancyArrowPatch(
                    tuple(mids[a]),
                    tuple(mids[b]),
                    arrowstyle="-|>",
                    mutation_scale=7,
                    color="0.35",
                    lw=0.5,
                    alpha=0.7,
                    zorder=2,
                )
            )
    pts = np.array(list(mids.values())) if mids else np.zeros((0, 2))
    if len(pts):
        ax.plot(pts[:, 0], pts[:, 1], "o", ms=2.5, color="0.3", zorder=3)

    def draw(ids: list[int], color: str, lw: float, z: int, alpha: float = 0.9) -> None:
        lines = [lanes[i].centerline for i in ids if i in lanes]
        if lines:
            ax.add_collection(
                LineCollection(lines, colors=color, linewidths=lw, alpha=alpha, zorder=z)
            )

    goal_int = [g for g in goals if g in lanes and lanes[g].is_intersection]
    draw(cand, "tab:blue", 10.0, 4, alpha=0.35)
    draw([g for g in goals if g not in goal_int], "tab:orange", 3.5, 5)
    draw(goal_int, "tab:red", 3.5, 5)
    if result.source_lane is not None:
        draw([result.source_lane], "tab:green", 3.5, 6)
    # Lane ids: goal lanes at their middle, candidates a third of the way, left or right.
    for n, i in enumerate([*goals, *cand]):
        if i not in lanes:
            continue
        line = lanes[i].centerline
        is_cand = i in cand and i not in goals
        at = _midpoint(line[: max(2, len(line) // 2)]) if is_cand else mids.get(i, line[0])
        side = -1 if is_cand and n % 2 else 1
        label = f"source {i}" if i == result.source_lane else str(i)
        ax.annotate(
            label,
            (float(at[0]), float(at[1])),
            fontsize=7,
            color="0.1",
            zorder=8,
            xytext=(6 * side, 3),
            textcoords="offset points",
            ha="left" if side > 0 else "right",
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7},
        )
    ax.add_patch(
        Circle(tuple(position), search_radius_m, fill=False, ls="--", ec="tab:blue", lw=1.0)
    )
    if history is not None:
        ax.plot(history[:, 0], history[:, 1], "k-", lw=1.8, zorder=7)
    ax.plot(*position, "k^", ms=9, zorder=9)
    ax.annotate(
        "",
        xy=(position[0] + 6.0 * math.cos(heading), position[1] + 6.0 * math.sin(heading)),
        xytext=tuple(position),
        arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5},
        zorder=9,
    )
    shown = [lanes[i].centerline for i in [*cand, *goals] if i in lanes]
    box = np.concatenate([*shown, position[None, :]]) if shown else position[None, :]
    lo, hi = box.min(axis=0) - VIEW_MARGIN_M, box.max(axis=0) + VIEW_MARGIN_M
    center, half = (lo + hi) / 2.0, max(MIN_VIEW_HALF_M, float((hi - lo).max()) / 2.0)
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (city frame)")
    ax.set_ylabel("y [m]")
    tag = "unknown" if result.tag is None else f"{result.tag} ({result.scene_type})"
    line2 = f"tag = {tag}" + (f": {result.reason}" if result.reason else "")
    ax.set_title(f"{title}\n{line2}" if title else line2, fontsize=10)
    handles = [
        Line2D([], [], color="0.55", lw=0.7, marker="o", ms=3, mfc="0.3", label="lane graph"),
        Line2D([], [], color="tab:blue", lw=8, alpha=0.35, label=f"candidate lanes ({len(cand)})"),
        Line2D([], [], color="tab:green", lw=4, label="source lane"),
        Line2D([], [], color="tab:orange", lw=3.5, label="goal lanes"),
        Line2D([], [], color="tab:red", lw=3.5, label="goal lanes in an intersection"),
        Line2D(
            [], [], color="tab:blue", ls="--", lw=1, label=f"search radius {search_radius_m:g} m"
        ),
        Line2D([], [], color="k", lw=1.8, marker="^", label="focal history, pose at t=49"),
    ]
    ax.legend(handles=handles, loc="lower right", fontsize=7.5, framealpha=0.9)
    fig.tight_layout()
    return save_figure(fig, Path(out_path), dpi=120)


def plot_scenario(
    files: ScenarioFiles, settings: ClassifierSettings, out_path: Path | str
) -> tuple[Path, SceneResult]:
    """Classify one scenario and draw it (Figure 2).

    Args:
        files: the scenario's files.
        settings: the classifier settings.
        out_path: destination ``.png``.

    Returns:
        The written path and Algorithm 1's result.

    Raises:
        PlotError: the scenario is not kept by the scan policy (no focal track, bad map ...).
    """
    record = read_scenario(files)
    if record.skip_reason is not None or record.focal is None or record.vector_map is None:
        raise PlotError(
            f"{files.parquet_path}: cannot draw: {record.skip_reason}"
            + (f": {record.error}" if record.error else "")
        )
    focal, vm = record.focal, record.vector_map
    graph = get_lane_graph(vm)
    pos, heading = focal.position_at_current, focal.heading_at_current
    result = classify_scene(graph, pos, heading, settings, speed=focal.speed_at_current)
    history = focal.positions[: int(np.searchsorted(focal.timesteps, CURRENT_STEP, side="right"))]
    path = plot_classification(
        vm,
        graph,
        result,
        pos,
        heading,
        out_path,
        search_radius_m=settings.search_radius_m,
        history=history,
        title=f"scenario {files.scenario_id} (Algorithm 1)",
    )
    return path, result
