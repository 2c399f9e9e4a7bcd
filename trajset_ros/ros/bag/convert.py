"""AV2 forecasting scenarios -> rosbag2 MCAP files, one per scenario (SPEC section 7).

The topics and their content are those of :mod:`trajset_ros.bag.scene_topics`. Log time =
header stamp = the scenario's timestamps (av2's ``linspace`` of start/end, rounded to integer
nanoseconds). The scenario table is read with the data layer's pyarrow column reader
(:func:`trajset_ros.argoverse.scenarios.read_scenario_columns`), never through av2's per-state
objects, and :func:`convert_many` runs scenarios on the package's process pool
(:class:`trajset_ros.core.process_pool.TaskRunner`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import orjson

from trajset_ros.argoverse.scenarios import (
    METADATA_COLUMNS,
    TRACK_COLUMNS,
    ScenarioError,
    ScenarioFiles,
    find_scenarios,
    focal_track_from_columns,
    read_scenario_columns,
    scenario_timestamps_ns,
    source_log_id,
)
from trajset_ros.bag.scene_topics import (
    AGENT_DTYPE,
    CUSTOM_FOCAL_TRACK_ID,
    CUSTOM_LOG_ID,
    CUSTOM_SCENARIO_ID,
    CUSTOM_SOURCE_MAP,
    CUSTOM_SOURCE_PARQUET,
    MAP_FRAME,
    OBJECT_TYPES,
    POINTFIELD_TYPES,
    TOPIC_AGENTS,
    TOPIC_FOCAL,
    TOPIC_FUTURE,
    TOPIC_MAP,
    TOPIC_SCENARIO,
    TOPICS,
)
from trajset_ros.bag.writer import BagWriter
from trajset_ros.core.array_types import NDArrayFloat64, NDArrayInt
from trajset_ros.core.constants import NUM_OBSERVED_STEPS
from trajset_ros.core.errors import TrajsetError
from trajset_ros.core.process_pool import TaskRunner, default_workers


class ConversionError(TrajsetError):
    """A scenario that cannot be converted; the message names the file and the fault."""


@dataclass(frozen=True)
class SceneData:
    """One scenario's content as written into a bag (ROS-free arrays).

    Attributes:
        scenario_id: the scenario id (file name).
        city_name: the city.
        focal_track_id: the focal track's id.
        timestamps_ns: (110,) int64 scenario timestamps.
        map_json: the map file's text.
        track_ids: (T,) the track table's ids, sorted.
        track_types: (T,) object type names.
        track_categories: (T,) AV2 track categories.
        focal_steps: (F,) timesteps of the focal track.
        focal_positions: (F, 2) map frame.
        focal_headings: (F,) radians.
        focal_velocities: (F, 2) map frame, m/s.
        agent_steps: (R,) timestep of each other-track row (observed steps only).
        agents: (R,) :data:`AGENT_DTYPE` rows, sorted by step then track index.
        table_scenario_id: the id the table's own ``scenario_id`` column holds (it survives a
            renamed copy; recorded in ``custom_data`` for provenance), else the file name's.
    """

    scenario_id: str
    city_name: str
    focal_track_id: str
    timestamps_ns: NDArrayInt
    map_json: str
    track_ids: npt.NDArray[np.object_]
    track_types: npt.NDArray[np.object_]
    track_categories: NDArrayInt
    focal_steps: NDArrayInt
    focal_positions: NDArrayFloat64
    focal_headings: NDArrayFloat64
    focal_velocities: NDArrayFloat64
    agent_steps: NDArrayInt
    agents: npt.NDArray[Any]
    map_id: str | None = None
    slice_id: str | None = None
    table_scenario_id: str = ""

    def scenario_json(self) -> dict[str, Any]:
        """The ``/av2/scenario`` document."""
        return {
            "scenario_id": self.scenario_id,
            "city_name": self.city_name,
            "focal_track_id": self.focal_track_id,
            "map_id": self.map_id,
            "slice_id": self.slice_id,
            "timestamps_ns": self.timestamps_ns.tolist(),
            "num_observed_steps": NUM_OBSERVED_STEPS,
            "object_types": list(OBJECT_TYPES),
            "tracks": [
                {"id": str(i), "object_type": str(t), "category": int(c)}
                for i, t, c in zip(
                    self.track_ids, self.track_types, self.track_categories, strict=True
                )
            ],
        }


def read_scene(files: ScenarioFiles) -> SceneData:
    """Read one scenario (pyarrow columns) and its map text.

    Raises:
        ConversionError: missing or unreadable parquet or map, missing column, no focal track.
    """
    src = str(files.parquet_path)
    if not files.has_map:
        raise ConversionError(f"{src}: no map file beside it (expected {files.map_path.name})")
    try:
        cols = read_scenario_columns(files.parquet_path)
        for name in (*TRACK_COLUMNS, *METADATA_COLUMNS):
            if name not in cols:
                raise ScenarioError(f"{src}: missing column '{name}'")
        focal = focal_track_from_columns(cols, source=src)
        ts = np.rint(scenario_timestamps_ns(cols, source=src)).astype(np.int64)
    except ScenarioError as exc:
        raise ConversionError(str(exc)) from None
    try:
        map_bytes = files.map_path.read_bytes()
        doc = orjson.loads(map_bytes)
    except (OSError, orjson.JSONDecodeError) as exc:
        raise ConversionError(f"{files.map_path}: unreadable map JSON ({exc})") from None
    if not isinstance(doc, dict) or "lane_segments" not in doc:
        raise ConversionError(f"{files.map_path}: not an AV2 map (no 'lane_segments')")
    steps = np.asarray(cols["timestep"], dtype=np.int64)
    if len(ts) == 0 or steps.min() < 0 or steps.max() >= len(ts):
        raise ConversionError(
            f"{src}: field 'timestep' outside 0..{len(ts) - 1} (num_timestamps {len(ts)})"
        )
    track_col = cols["track_id"].astype(str)
    track_ids, first, inverse = np.unique(track_col, return_index=True, return_inverse=True)
    types = cols["object_type"].astype(str)
    cats = np.asarray(cols["object_category"], dtype=np.int64)
    type_code = {name: i for i, name in enumerate(OBJECT_TYPES)}
    unknown = type_code["unknown"]
    others = (track_col != focal.track_id) & (steps < NUM_OBSERVED_STEPS)
    rows = np.flatnonzero(others)
    order = np.lexsort((inverse[rows], steps[rows]))
    rows = rows[order]
    agents = np.zeros(len(rows), dtype=AGENT_DTYPE)
    agents["position_x"] = cols["position_x"][rows]
    agents["position_y"] = cols["position_y"][rows]
    agents["x"] = agents["position_x"]
    agents["y"] = agents["position_y"]
    agents["heading"] = cols["heading"][rows]
    agents["velocity_x"] = cols["velocity_x"][rows]
    agents["velocity_y"] = cols["velocity_y"][rows]
    agents["track_index"] = inverse[rows]
    agents["object_type"] = [type_code.get(t, unknown) for t in types[rows]]
    agents["category"] = cats[rows]
    map_id = cols.get("map_id")
    slice_id = cols.get("slice_id")
    return SceneData(
        table_scenario_id=focal.scenario_id or files.scenario_id,
        scenario_id=files.scenario_id,
        city_name=focal.city_name,
        focal_track_id=focal.track_id,
        timestamps_ns=ts,
        map_json=map_bytes.decode("utf-8"),
        track_ids=track_ids.astype(object),
        track_types=types[first].astype(object),
        track_categories=cats[first],
        focal_steps=focal.timesteps,
        focal_positions=focal.positions,
        focal_headings=focal.headings,
        focal_velocities=focal.velocities,
        agent_steps=steps[rows],
        agents=agents,
        map_id=None if map_id is None else str(map_id[0]),
        slice_id=None if slice_id is None else str(slice_id[0]),
    )


def scene_messages(scene: SceneData) -> list[tuple[str, int, bytes]]:
    """The scene's messages as (topic, log time ns, CDR bytes), in log-time order.

    CDR bytes come from ``rclpy.serialization.serialize_message``, their alignment padding
    zeroed (``ros/bag/cdr.py``), so the same scene always gives the same bytes.
    """
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    from sensor_msgs.msg import PointCloud2, PointField
    from std_msgs.msg import String

    from trajset_ros.ros.bag.cdr import serialize
    from trajset_ros.ros.track_msgs import odometry_arrays, odometry_msg, set_stamp

    ts = scene.timestamps_ns
    t0 = int(ts[0])
    out: list[tuple[str, int, bytes]] = []
    out.append((TOPIC_MAP, t0, serialize(String(data=scene.map_json))))
    scen = orjson.dumps(scene.scenario_json()).decode("utf-8")
    out.append((TOPIC_SCENARIO, t0, serialize(String(data=scen))))

    fields = [
        PointField(
            name=name,
            offset=int(AGENT_DTYPE.fields[name][1]),  # type: ignore[index]
            datatype=POINTFIELD_TYPES[AGENT_DTYPE.fields[name][0].str],  # type: ignore[index]
            count=1,
        )
        for name in AGENT_DTYPE.names or ()
        if not name.startswith("_")
    ]
    focal_obs = scene.focal_steps < NUM_OBSERVED_STEPS
    qz, qw, twist = odometry_arrays(scene.focal_headings, scene.focal_velocities)
    focal_at = {int(s): i for i, s in enumerate(scene.focal_steps) if focal_obs[i]}
    bounds = np.searchsorted(scene.agent_steps, np.arange(NUM_OBSERVED_STEPS + 1))
    agent_bytes = scene.agents.tobytes()
    item = AGENT_DTYPE.itemsize
    for step in range(min(NUM_OBSERVED_STEPS, len(ts))):
        t = int(ts[step])
        i = focal_at.get(step)
        if i is not None:
            odo = odometry_msg(
                scene.focal_track_id,
                t,
                float(scene.focal_positions[i, 0]),
                float(scene.focal_positions[i, 1]),
                0.0,
                vx=float(twist[i, 0]),
                vy=float(twist[i, 1]),
                frame_id=MAP_FRAME,
                orientation=(0.0, 0.0, float(qz[i]), float(qw[i])),
            )
            out.append((TOPIC_FOCAL, t, serialize(odo)))
        lo, hi = int(bounds[step]), int(bounds[step + 1])
        cloud = PointCloud2()
        set_stamp(cloud.header.stamp, t)
        cloud.header.frame_id = MAP_FRAME
        cloud.height = 1
        cloud.width = hi - lo
        cloud.fields = fields
        cloud.is_bigendian = False
        cloud.point_step = item
        cloud.row_step = item * (hi - lo)
        cloud.data = agent_bytes[lo * item : hi * item]
        cloud.is_dense = True
        out.append((TOPIC_AGENTS, t, serialize(cloud)))

    future = np.flatnonzero(scene.focal_steps >= NUM_OBSERVED_STEPS)
    stamp_ns: int = int(ts[min(NUM_OBSERVED_STEPS, len(ts)) - 1])
    path = Path()
    set_stamp(path.header.stamp, stamp_ns)
    path.header.frame_id = MAP_FRAME
    poses = []
    for j in future:
        ps = PoseStamped()
        set_stamp(ps.header.stamp, int(ts[scene.focal_steps[j]]))
        ps.header.frame_id = MAP_FRAME
        ps.pose.position.x = float(scene.focal_positions[j, 0])
        ps.pose.position.y = float(scene.focal_positions[j, 1])
        ps.pose.orientation.z = float(qz[j])
        ps.pose.orientation.w = float(qw[j])
        poses.append(ps)
    path.poses = poses
    out.append((TOPIC_FUTURE, stamp_ns, serialize(path)))
    out.sort(key=lambda m: m[1])  # stable: map, scenario, then per step focal before agents
    return out


def output_path(out_dir: Path, scenario_id: str, bag_dir: bool = False) -> Path:
    """``<out>/<scenario_id>.mcap`` (or the bag folder ``<out>/<scenario_id>``)."""
    return out_dir / scenario_id if bag_dir else out_dir / f"{scenario_id}.mcap"


def convert_scene(
    files: ScenarioFiles,
    out_dir: Path,
    compression: str = "zstd",
    bag_dir: bool = False,
    fsync: bool = False,
) -> Path:
    """Convert one scenario into one bag (written atomically).

    Args:
        files: the scenario.
        out_dir: output folder.
        compression: chunk compression (``none``, ``lz4``, ``zstd``).
        bag_dir: write a rosbag2 bag folder (``metadata.yaml`` + ``<id>_0.mcap``).
        fsync: fsync each file before its rename (off by default: the rename already keeps
            half-written files out of sight; fsync only adds durability against power loss).

    Returns:
        The written path.

    Raises:
        ConversionError: the scenario cannot be read.
    """
    scene = read_scene(files)
    messages = scene_messages(scene)
    custom = {
        CUSTOM_SOURCE_PARQUET: files.parquet_path.name,
        CUSTOM_SOURCE_MAP: files.map_path.name,
        CUSTOM_SCENARIO_ID: scene.table_scenario_id or scene.scenario_id,
        CUSTOM_FOCAL_TRACK_ID: scene.focal_track_id,
    }
    try:
        log_id = source_log_id(files)
    except ScenarioError as exc:
        raise ConversionError(str(exc)) from None
    if log_id is not None:  # a window converted from a sensor log: splits go by log
        custom[CUSTOM_LOG_ID] = log_id
    dest = output_path(out_dir, scene.scenario_id, bag_dir)
    with BagWriter(
        dest,
        compression=compression,
        custom_data=custom,
        bag_dir=bag_dir,
        in_memory=True,
        fsync=fsync,
    ) as writer:
        for spec in TOPICS:
            writer.add_topic(spec)
        for topic, t, data in messages:
            writer.write(topic, t, data)
    return dest


@dataclass(frozen=True)
class ConversionResult:
    """Outcome of one scenario: the bag written, or the error."""

    scenario: str
    path: Path | None
    error: str | None = None


def _convert_one(args: tuple[ScenarioFiles, Path, str, bool, bool]) -> ConversionResult:
    files, out_dir, compression, bag_dir, fsync = args
    try:
        return ConversionResult(
            str(files.parquet_path), convert_scene(files, out_dir, compression, bag_dir, fsync)
        )
    except (ValueError, OSError) as exc:
        return ConversionResult(str(files.parquet_path), None, str(exc))


def collect_scenarios(inputs: Iterable[Path | str]) -> list[ScenarioFiles]:
    """Every scenario under the given scenario folders, files or dataset roots (no repeats).

    Raises:
        ConversionError: an input holds no scenario.
    """
    out: dict[Path, ScenarioFiles] = {}
    for item in inputs:
        try:
            for f in find_scenarios(item):
                out.setdefault(f.parquet_path.resolve(), f)
        except ScenarioError as exc:
            raise ConversionError(str(exc)) from None
    return list(out.values())


def convert_many(
    scenarios: Sequence[ScenarioFiles],
    out_dir: Path,
    jobs: int | None = None,
    compression: str = "zstd",
    bag_dir: bool = False,
    fsync: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> list[ConversionResult]:
    """Convert scenarios on a process pool; a bad scenario is reported, the rest still convert.

    Args:
        scenarios: from :func:`collect_scenarios`.
        out_dir: output folder.
        jobs: worker processes (default: every core; 1 or less runs in this process).
        compression: chunk compression.
        bag_dir: write rosbag2 bag folders.
        fsync: fsync each file before its rename.
        progress: called as ``progress(done, total)`` after each scenario.

    Returns:
        One result per scenario, in input order.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    tasks = [(f, out_dir, compression, bag_dir, fsync) for f in scenarios]
    workers = default_workers() if jobs is None else max(1, jobs)
    results: list[ConversionResult | None] = [None] * len(tasks)
    with TaskRunner(workers if len(tasks) > 1 else 1) as runner:
        for done, (idx, result) in enumerate(runner.run(_convert_one, enumerate(tasks)), 1):
            results[idx] = result
            if progress is not None:
                progress(done, len(tasks))
    return [r for r in results if r is not None]
