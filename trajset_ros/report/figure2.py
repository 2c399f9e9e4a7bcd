"""The paper's Figure 2: Algorithm 1's steps drawn on real scenes, four panels a scene (PNG).

As the paper's caption draws it, each scene is one row of four panels, the focal track's
past in green and its future in red in each:

(a) drivable regions: the drivable area (grey) and the lane connections (grey);
(b) node construction: a node per lane (at its middle) and the lane connections as node edges
    (blue); the source node (Algorithm 1, line 6) in violet;
(c) reachable lanes: the candidate lanes within the search radius and heading threshold (line
    5, blue band), the source lane (violet) and the goal lanes reachable from it by DFS (lines
    7-8, orange; brown where they are intersection lanes), the tag (lines 9-10) beside the row;
(d) the complete scene with actor tracks: every other actor's observed track (read through
    av2's ``load_argoverse_scenario_parquet``) and its position at t=49.

Several scenes go in one figure, one row each (:data:`SCENES_PER_FIGURE` a page).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from trajset_ros.argoverse.scan import read_scenario
from trajset_ros.argoverse.scenarios import ScenarioFiles
from trajset_ros.argoverse.vector_map import VectorMap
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
# Scenes (rows) per figure: more scenes go on further pages (OUT_2.png, ...).
SCENES_PER_FIGURE: Final[int] = 4
PAST_COLOR: Final[str] = "tab:green"
FUTURE_COLOR: Final[str] = "tab:red"
SOURCE_COLOR: Final[str] = "darkviolet"
PANEL_TITLES: Final[tuple[str, ...]] = (
    "(a) Drivable regions",
    "(b) Node construction for traversable lanes",
    "(c) Reachable lanes",
    "(d) Complete scene with actor tracks",
)


class PlotError(TrajsetError):
    """A scenario that cannot be drawn (unreadable files, no focal track)."""


@dataclass(frozen=True)
class SceneDrawing:
    """One scene to draw: its map, Algorithm 1's result and the tracks.

    Attributes:
        vector_map: the scene's map.
        graph: its lane graph.
        result: Algorithm 1's result for the focal pose.
        position: (2,) focal position at t=49 in the map frame.
        heading: focal heading at t=49 in radians.
        search_radius_m: the candidate search radius (drawn as a circle).
        history: (H, 2) observed focal positions (green), or None.
        future: (F, 2) focal future positions (red), or None.
        actors: each other actor's (n, 2) observed positions, the last at t=49 or before.
        title: the row's title.
        scenario_id: the scenario's id ("" when drawn from a bare pose).
    """

    vector_map: VectorMap
    graph: LaneGraph
    result: SceneResult
    position: NDArrayFloat
    heading: float
    search_radius_m: float
    history: NDArrayFloat | None = None
    future: NDArrayFloat | None = None
    actors: tuple[NDArrayFloat, ...] = field(default_factory=tuple)
    title: str = ""
    scenario_id: str = ""


def _midpoint(line: NDArrayFloat) -> NDArrayFloat:
    """The point halfway along a polyline (by arc length)."""
    seg = np.hypot(*np.diff(line, axis=0).T)
    if len(seg) == 0 or seg.sum() == 0.0:
        return np.asarray(line[0], dtype=np.float64)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    half = s[-1] / 2.0
    return np.array([np.interp(half, s, line[:, 0]), np.interp(half, s, line[:, 1])])


def _view(scene: SceneDrawing) -> tuple[NDArrayFloat, float]:
    """The centre and half-width of a scene's square view (candidates, goals, the pose)."""
    lanes = scene.vector_map.lanes
    ids = [c.lane_id for c in scene.result.candidates] + list(scene.result.goal_lanes)
    shown = [lanes[i].centerline for i in ids if i in lanes]
    pos = scene.position[None, :]
    box = np.concatenate([*shown, pos]) if shown else pos
    lo, hi = box.min(axis=0) - VIEW_MARGIN_M, box.max(axis=0) + VIEW_MARGIN_M
    return (lo + hi) / 2.0, max(MIN_VIEW_HALF_M, float((hi - lo).max()) / 2.0)


def _base(ax: Any, scene: SceneDrawing, *, lanes_color: str = "0.55") -> None:
    """The drivable area, every lane's centerline and the focal past / future / pose."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Polygon

    vm = scene.vector_map
    for area in vm.drivable_areas:
        ax.add_patch(Polygon(area, closed=True, fc="0.90", ec="0.75", lw=0.6, zorder=0))
    ids = [int(i) for i in scene.graph.lane_ids]
    lines = [vm.lanes[i].centerline for i in ids if i in vm.lanes]
    ax.add_collection(LineCollection(lines, colors=lanes_color, linewidths=0.7, zorder=1))
    if scene.history is not None:
        ax.plot(scene.history[:, 0], scene.history[:, 1], "-", color=PAST_COLOR, lw=2.2, zorder=7)
    if scene.future is not None:
        ax.plot(scene.future[:, 0], scene.future[:, 1], "-", color=FUTURE_COLOR, lw=2.4, zorder=8)
    x, y = scene.position
    # the pose at t=49: a marker pointing along the heading (the future stays visible)
    ax.plot(x, y, marker=(3, 0, math.degrees(scene.heading) - 90.0), ms=9, color="k", zorder=9)


def _connections(ax: Any, scene: SceneDrawing, mids: dict[int, NDArrayFloat], color: str) -> None:
    """The lane graph's edges (successor connections) as arrows between lane middles."""
    from matplotlib.patches import FancyArrowPatch

    for a, b in scene.graph.graph.edges():
        if a in mids and b in mids:
            ax.add_patch(
                FancyArrowPatch(
                    tuple(mids[a]),
                    tuple(mids[b]),
                    arrowstyle="-|>",
                    mutation_scale=7,
                    color=color,
                    lw=0.7,
                    alpha=0.8,
                    zorder=2,
                )
            )


def _lanes(
    ax: Any, scene: SceneDrawing, ids: Sequence[int], color: str, lw: float, z: int, a: float
) -> None:
    from matplotlib.collections import LineCollection

    lanes = scene.vector_map.lanes
    lines = [lanes[i].centerline for i in ids if i in lanes]
    if lines:
        ax.add_collection(LineCollection(lines, colors=color, linewidths=lw, alpha=a, zorder=z))


def _draw_row(axes: Sequence[Any], scene: SceneDrawing) -> None:
    """The four panels of one scene (module docstring)."""
    from matplotlib.patches import Circle

    lanes = scene.vector_map.lanes
    r = scene.result
    ids = [int(i) for i in scene.graph.lane_ids]
    mids = {i: _midpoint(lanes[i].centerline) for i in ids if i in lanes}
    cand = [c.lane_id for c in r.candidates]
    goals = [g for g in r.goal_lanes if g != r.source_lane]
    goal_int = [g for g in goals if g in lanes and lanes[g].is_intersection]
    # (a) drivable regions and the grey connections between lanes
    _base(axes[0], scene)
    _connections(axes[0], scene, mids, "0.45")
    # (b) nodes and their edges (blue), the source node (violet)
    _base(axes[1], scene, lanes_color="0.80")
    _connections(axes[1], scene, mids, "tab:blue")
    pts = np.array(list(mids.values())) if mids else np.zeros((0, 2))
    if len(pts):
        axes[1].plot(pts[:, 0], pts[:, 1], "o", ms=3, color="tab:blue", zorder=3)
    if r.source_lane is not None and r.source_lane in mids:
        sx, sy = mids[r.source_lane]
        axes[1].plot(sx, sy, "o", ms=9, color=SOURCE_COLOR, zorder=8)
    # (c) candidates, source lane, reachable goal lanes
    _base(axes[2], scene, lanes_color="0.70")
    _lanes(axes[2], scene, cand, "tab:blue", 10.0, 4, 0.35)
    _lanes(axes[2], scene, [g for g in goals if g not in goal_int], "tab:orange", 3.5, 5, 0.9)
    _lanes(axes[2], scene, goal_int, "tab:brown", 3.5, 5, 0.8)
    if r.source_lane is not None:
        _lanes(axes[2], scene, [r.source_lane], SOURCE_COLOR, 3.5, 6, 0.9)
    axes[2].add_patch(
        Circle(
            tuple(scene.position), scene.search_radius_m, fill=False, ls="--", ec="tab:blue", lw=1
        )
    )
    # (d) the complete scene with the other actors' tracks
    _base(axes[3], scene)
    for track in scene.actors:
        axes[3].plot(track[:, 0], track[:, 1], "-", color="tab:blue", lw=0.9, alpha=0.6, zorder=5)
        axes[3].plot(*track[-1], "s", ms=3.5, color="tab:blue", zorder=6)
    center, half = _view(scene)
    for ax, title in zip(axes, PANEL_TITLES, strict=True):
        ax.set_xlim(center[0] - half, center[0] + half)
        ax.set_ylim(center[1] - half, center[1] + half)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
    tag = "unknown" if r.tag is None else f"{r.tag} ({r.scene_type})"
    line = f"tag = {tag}" + (f": {r.reason}" if r.reason else "")
    src = "" if r.source_lane is None else f"; source lane {r.source_lane}"
    axes[0].set_ylabel(f"{scene.title}\n{line}{src}", fontsize=8)


def _legend(fig: Any, search_radius_m: float) -> None:
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], color=PAST_COLOR, lw=2.2, label="past trajectory (focal track)"),
        Line2D([], [], color=FUTURE_COLOR, lw=2.2, label="future trajectory"),
        Line2D([], [], color="0.45", lw=0.8, label="lane connections"),
        Line2D([], [], color="tab:blue", lw=0.8, marker="o", ms=3, label="nodes and edges"),
        Line2D([], [], color=SOURCE_COLOR, lw=3, marker="o", ms=6, label="source node / lane"),
        Line2D([], [], color="tab:blue", lw=8, alpha=0.35, label="candidate lanes"),
        Line2D([], [], color="tab:orange", lw=3.5, label="goal lanes"),
        Line2D([], [], color="tab:brown", lw=3.5, alpha=0.8, label="goal lanes in an intersection"),
        Line2D([], [], color="k", lw=0, marker="^", ms=7, label="focal pose at t=49"),
        Line2D(
            [], [], color="tab:blue", ls="--", lw=1, label=f"search radius {search_radius_m:g} m"
        ),
        Line2D([], [], color="tab:blue", lw=0.9, marker="s", ms=3.5, label="other actors"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=8, frameon=False)


def draw_figure2(scenes: Sequence[SceneDrawing], out_path: Path | str) -> Path:
    """Draw scenes as Figure 2, one row of four panels each, and write the PNG.

    Args:
        scenes: the scenes (at least one).
        out_path: destination ``.png``.

    Returns:
        The written path.
    """
    rows = len(scenes)
    height = 4.6 * rows + 0.7
    fig, axes = pyplot().subplots(rows, 4, figsize=(18.0, height), squeeze=False)
    for row, scene in zip(axes, scenes, strict=True):
        _draw_row(row, scene)
    _legend(fig, scenes[0].search_radius_m)
    fig.tight_layout(rect=(0.0, 0.7 / height, 1.0, 1.0))
    return save_figure(fig, Path(out_path), dpi=100)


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
    """Draw Algorithm 1 on one focal pose (no tracks but its history) and write it as PNG."""
    scene = SceneDrawing(
        vector_map, graph, result, position, heading, search_radius_m, history, title=title
    )
    return draw_figure2([scene], out_path)


def _other_actors(files: ScenarioFiles, focal_id: str) -> tuple[NDArrayFloat, ...]:
    """Every other actor's observed positions up to t=49, through av2's own loader."""
    from av2.datasets.motion_forecasting.scenario_serialization import (
        load_argoverse_scenario_parquet,
    )

    scenario = load_argoverse_scenario_parquet(files.parquet_path)
    out: list[NDArrayFloat] = []
    for track in scenario.tracks:
        if track.track_id == focal_id:
            continue
        states = sorted(
            (s for s in track.object_states if s.timestep <= CURRENT_STEP), key=lambda s: s.timestep
        )
        if states:
            out.append(np.array([s.position for s in states], dtype=np.float64).reshape(-1, 2))
    return tuple(out)


def scene_drawing(files: ScenarioFiles, settings: ClassifierSettings) -> SceneDrawing:
    """Read and classify one scenario for Figure 2.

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
    try:
        future = np.concatenate([pos[None, :], focal.future_map()])
    except ValueError:  # a track without all 110 steps: no future drawn
        future = None
    return SceneDrawing(
        vm,
        graph,
        result,
        pos,
        heading,
        settings.search_radius_m,
        history,
        future,
        _other_actors(files, focal.track_id),
        f"scenario {files.scenario_id}",
        files.scenario_id,
    )


def plot_scenario(
    files: ScenarioFiles, settings: ClassifierSettings, out_path: Path | str
) -> tuple[Path, SceneResult]:
    """Classify one scenario and draw it (Figure 2, one row).

    Returns:
        The written path and Algorithm 1's result.

    Raises:
        PlotError: the scenario is not kept by the scan policy (no focal track, bad map ...).
    """
    scene = scene_drawing(files, settings)
    return draw_figure2([scene], out_path), scene.result


def page_paths(out: Path, n_scenes: int) -> list[Path]:
    """The figure files for ``n_scenes`` scenes: ``OUT.png``, then ``OUT_2.png``, ..."""
    pages = max(1, math.ceil(n_scenes / SCENES_PER_FIGURE))
    return [
        out if i == 0 else out.with_name(f"{out.stem}_{i + 1}{out.suffix}") for i in range(pages)
    ]
