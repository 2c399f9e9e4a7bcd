"""Scene bags (``trajset bag from-av2``) as evaluation scenes (``trajset evaluate``).

A bag names its scene in the rosbag2 metadata (``custom_data``: ``trajset_ros.scenario_id``;
``trajset_ros.log_id`` when the converter records it) and on ``/av2/scenario`` (the scenario
JSON; a window converted from a sensor log carries its log id as ``slice_id``). The t=49 state
is the last ``/av2/focal_track`` message of the observed steps, the true future
``/av2/focal_future`` (``nav_msgs/Path``) and the map ``/av2/map``. Messages are decoded with
``rclpy.serialization`` (no node, no ``rclpy.init``).
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
import orjson

from trajset_ros.argoverse.focal import (
    KEPT_OBJECT_TYPE,
    SKIP_BAD_MAP,
    SKIP_MISSING_MAP,
    SKIP_MISSING_STEPS,
    SKIP_NON_FINITE,
    SKIP_NOT_VEHICLE,
)
from trajset_ros.argoverse.vector_map import MapFormatError, VectorMap
from trajset_ros.bag.errors import BagError
from trajset_ros.bag.reader import BagContents, open_bag
from trajset_ros.bag.scene_topics import (
    CUSTOM_LOG_ID,
    CUSTOM_SCENARIO_ID,
    TOPIC_FOCAL,
    TOPIC_FUTURE,
    TOPIC_MAP,
    TOPIC_SCENARIO,
)
from trajset_ros.core.stamps import join_ns
from trajset_ros.evaluate.scenes import (
    KIND_BAG,
    SKIP_BAD_BAG,
    SKIP_NO_FUTURE,
    EvalScene,
    SceneRef,
    SceneSkipError,
    check_future,
)

SKIP_NO_MAP: Final[str] = SKIP_MISSING_MAP


def _custom(bag: BagContents) -> dict[str, str]:
    info = bag.metadata.get("rosbag2_bagfile_information", bag.metadata)
    custom = info.get("custom_data") if isinstance(info, dict) else None
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def _scenario_doc(bag: BagContents) -> dict[str, Any]:
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    for _, _, data in bag.messages([TOPIC_SCENARIO]):
        doc = orjson.loads(deserialize_message(data, String).data)
        return doc if isinstance(doc, dict) else {}
    return {}


def _ns(stamp: Any) -> int:
    return join_ns(stamp.sec, stamp.nanosec)


def _object_type(doc: dict[str, Any], track_id: str) -> str | None:
    """The focal track's object type from the ``/av2/scenario`` track table (None: unknown)."""
    for t in doc.get("tracks", ()):
        if isinstance(t, dict) and t.get("id") == track_id:
            return str(t.get("object_type"))
    return None


def bag_ref(path: Path) -> SceneRef:
    """Name one bag's scene: its scenario id and source log (read from the bag).

    Raises:
        BagError: an unreadable bag, or one that names no scenario (names the file).
    """
    bag = open_bag(path, verify=False)
    custom = _custom(bag)
    doc = _scenario_doc(bag) if TOPIC_SCENARIO in bag.topics else {}
    scenario_id = custom.get(CUSTOM_SCENARIO_ID) or doc.get("scenario_id")
    if not scenario_id:
        raise BagError(
            f"{bag.path}: names no scenario (custom_data {CUSTOM_SCENARIO_ID}, /av2/scenario)"
        )
    log_id = custom.get(CUSTOM_LOG_ID) or doc.get("slice_id") or None
    return SceneRef(
        kind=KIND_BAG,
        path=str(bag.path),
        scenario_id=str(scenario_id),
        log_id=str(log_id) if log_id else None,
        loader=load_bag_scene,
    )


def bag_scene_refs(paths: Sequence[Path]) -> tuple[list[SceneRef], list[tuple[str, str]]]:
    """The scenes of bags; bags that cannot be read come back as (``bad_bag``, message)."""
    refs: list[SceneRef] = []
    bad: list[tuple[str, str]] = []
    for p in paths:
        try:
            refs.append(bag_ref(p))
        except BagError as exc:
            bad.append((SKIP_BAD_BAG, str(exc)))
    return refs, bad


def load_bag_scene(ref: SceneRef) -> EvalScene:
    """Read one bag's scene (t=49 state, true future, map): :func:`load_bag_inputs`'s first part.

    Raises:
        SceneSkipError: as :func:`load_bag_inputs`.
    """
    return load_bag_inputs(ref)[0]


def load_bag_inputs(ref: SceneRef) -> tuple[EvalScene, Any, str]:
    """Read one bag in one pass: its scene, and the node's inputs (t=49 Odometry, map JSON).

    Raises:
        SceneSkipError: a bag without ``/av2/focal_future`` (``no_future``) or ``/av2/map``
            (``missing_map``), an unusable map or focal state, a corrupt bag.
    """
    # rclpy and the message modules only when a bag is read: importing this module (as
    # ``trajset evaluate`` and the replay evaluation do) must not load rclpy before the DDS
    # environment is pinned.
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    from trajset_ros.ros.track_msgs import track_state

    t0 = time.perf_counter()
    try:
        bag = open_bag(ref.path, verify=False)
        for topic, what, reason in (
            (TOPIC_FUTURE, "true future", SKIP_NO_FUTURE),
            (TOPIC_MAP, "map", SKIP_NO_MAP),
            (TOPIC_FOCAL, "focal track", SKIP_BAD_BAG),
        ):
            if topic not in bag.topics or bag.topics[topic].count == 0:
                raise SceneSkipError(reason, f"{ref.path}: no {topic} ({what}) in the bag")
        map_text: str | None = None
        focal: list[Any] = []
        future: Any = None
        doc: dict[str, Any] = {}
        for topic, _, data in bag.messages([TOPIC_MAP, TOPIC_FOCAL, TOPIC_FUTURE, TOPIC_SCENARIO]):
            if topic == TOPIC_SCENARIO and not doc:
                parsed = orjson.loads(deserialize_message(data, String).data)
                doc = parsed if isinstance(parsed, dict) else {}
            elif topic == TOPIC_MAP and map_text is None:
                map_text = deserialize_message(data, String).data
            elif topic == TOPIC_FOCAL:
                focal.append(deserialize_message(data, Odometry))
            elif topic == TOPIC_FUTURE:
                future = deserialize_message(data, PathMsg)
    except (BagError, orjson.JSONDecodeError) as exc:
        raise SceneSkipError(SKIP_BAD_BAG, f"{ref.path}: {exc}") from None
    odo = focal[-1]
    if _ns(odo.header.stamp) != _ns(future.header.stamp):  # the future is stamped at t=49
        raise SceneSkipError(SKIP_MISSING_STEPS, f"{ref.path}: {TOPIC_FOCAL} has no state at t=49")
    kind = _object_type(doc, odo.child_frame_id)
    if kind is not None and kind != KEPT_OBJECT_TYPE:
        raise SceneSkipError(
            SKIP_NOT_VEHICLE, f"{ref.path}: focal track is a {kind}, not a vehicle"
        )
    position, yaw, velocity = track_state(odo)
    if not math.isfinite(yaw):
        raise SceneSkipError(SKIP_NON_FINITE, f"{ref.path}: unusable orientation at t=49")
    fut = np.array([[p.pose.position.x, p.pose.position.y] for p in future.poses], np.float64)
    try:
        vector_map = VectorMap.from_json(map_text or "", source=f"{ref.path}:{TOPIC_MAP}")
    except MapFormatError as exc:
        raise SceneSkipError(SKIP_BAD_MAP, str(exc)) from None
    scene = EvalScene(
        scenario_id=ref.scenario_id,
        log_id=ref.log_id,
        source=ref.path,
        track_id=odo.child_frame_id,
        stamp_ns=_ns(odo.header.stamp),
        position=position,
        yaw=yaw,
        velocity=velocity,
        future=check_future(fut.reshape(-1, 2), ref.path),
        vector_map=vector_map,
        load_seconds=time.perf_counter() - t0,
        map_key=hashlib.sha256((map_text or "").encode()).hexdigest(),
    )
    return scene, odo, map_text or ""
