"""The compact outputs (SPEC section 6): ``AnchorSelection`` per answer, ``ServedSets`` latched.

A forecasting model scores a set's anchors in the actor frame: it needs which set and which of
its anchors are kept, not the placed coordinates. :func:`anchor_selection_msg` is one answer
in a few kilobytes (20 KB at K = 5,000 with every anchor kept: 4 bytes per kept id);
:func:`served_sets_msg` lists the served sets themselves (actor frame, names, sha256), once
per manifest, on a latched topic. A consumer rebuilds ``AnchorSet.xy`` from the two
(``examples/anchor_selection_consumer.py``, bit for bit).

Also the message-level constants every anchor message shares: the scene type ids
(``SCENE_*`` of the .msg files), the step period (``1 / SAMPLE_RATE_HZ``, 0.1 s) and the
actor-frame frame id of a track.
"""

from __future__ import annotations

import array
from collections.abc import Mapping
from typing import Any, Final

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Pose2D
from std_msgs.msg import Header
from trajset_msgs.msg import AnchorSelection, AnchorSet, ServedSet, ServedSets

from trajset_ros.core.constants import (
    NUM_FUTURE_STEPS,
    SAMPLE_RATE_HZ,
    SCENE_INTERSECTION,
    SCENE_NON_INTERSECTION,
    SCENE_UNKNOWN,
)
from trajset_ros.core.stamps import NS_PER_S, split_ns
from trajset_ros.serve.result import AnchorResult
from trajset_ros.sets.artifacts import TrajectorySet

SCENE_TYPE_IDS: Final[dict[str, int]] = {
    SCENE_UNKNOWN: AnchorSet.SCENE_UNKNOWN,
    SCENE_INTERSECTION: AnchorSet.SCENE_INTERSECTION,
    SCENE_NON_INTERSECTION: AnchorSet.SCENE_NON_INTERSECTION,
}
"""Scene type -> the ``SCENE_*`` id of AnchorSet and AnchorSelection (the same values)."""
STEP_PERIOD_NS: Final[int] = round(NS_PER_S / SAMPLE_RATE_HZ)
XY_UNIT: Final[str] = AnchorSet.XY_UNIT


def step_period() -> Duration:
    """The anchors' step period as a ``builtin_interfaces/Duration`` (0.1 s)."""
    sec, nanosec = split_ns(STEP_PERIOD_NS)
    return Duration(sec=sec, nanosec=nanosec)


def scene_type_id(scene_type: str) -> int:
    """The ``SCENE_*`` id of a scene type (``SCENE_UNKNOWN`` for anything else)."""
    return SCENE_TYPE_IDS.get(scene_type, SCENE_TYPE_IDS[SCENE_UNKNOWN])


def set_digests(sets: Mapping[str, TrajectorySet]) -> dict[str, str]:
    """Set name -> the sha256 of its trajectories (as the manifest lists it)."""
    return {s.name: str(s.metadata.get("sha256", "")) for s in sets.values()}


def anchor_selection_msg(
    result: AnchorResult, header: Header, digests: Mapping[str, str]
) -> AnchorSelection:
    """``~/output/anchor_selection`` of one answer.

    Args:
        result: the service's answer (a rejected one: ``valid`` False, no ids, its reason).
        header: the input's stamp and the map frame (the frame of the pose).
        digests: set name -> sha256 (:func:`set_digests` of the served sets).

    Returns:
        The message (its ``anchor_ids`` is the answer's ids, one copy).
    """
    msg = fill_answer(AnchorSelection(check_fields=True), result, header)
    msg.set_sha256 = digests.get(msg.set_name, "") if result.valid else ""
    x, y, yaw = result.pose
    msg.pose = Pose2D(x=float(x), y=float(y), theta=float(yaw))
    msg.placed = bool(result.placed)
    return msg


def fill_answer(msg: Any, result: AnchorResult, header: Header) -> Any:
    """Set the fields AnchorSet and AnchorSelection share from an answer; ``msg`` back.

    Args:
        msg: an ``AnchorSet`` or ``AnchorSelection`` made with ``check_fields=True`` (its
            ``anchor_ids`` setter then keeps the buffer).
        result: the service's answer.
        header: the message's header.

    Returns:
        ``msg``: header, valid, reason, track id, scene type and id, cluster, set name, K,
        kept ids, DAC share and mode.
    """
    msg.header = header
    msg.valid = bool(result.valid)
    msg.reason = result.reason or ""
    msg.track_id = result.track_id
    msg.scene_type = result.scene_type
    msg.scene_type_id = scene_type_id(result.scene_type)
    msg.cluster = result.cluster if result.valid else ""
    msg.set_name = result.set_name or ""
    msg.k_total = result.k_total
    msg.anchor_ids = ids_buffer(result)
    msg.dac = dac_share(result)
    msg.dac_mode = result.dac_mode
    return msg


def ids_buffer(result: AnchorResult) -> array.array[int]:
    """The kept ids as an ``array.array('I')`` (the buffer the messages carry)."""
    ids = array.array("I")
    ids.frombytes(np.ascontiguousarray(result.anchor_ids, dtype=np.uint32).view(np.uint8).data)
    return ids


def dac_share(result: AnchorResult) -> float:
    """The ``dac`` field: the share kept, 1 with DAC off, 0 when rejected."""
    if result.dac is not None:
        return float(result.dac)
    return 1.0 if result.valid else 0.0


def served_sets_msg(
    sets: Mapping[str, TrajectorySet], manifest_path: str, stamp: Time
) -> ServedSets:
    """``~/output/sets``: every distinct served set once, with the serve keys it answers.

    Args:
        sets: serve key -> set (``AnchorService.sets``: scene types and speed clusters).
        manifest_path: the manifest they were loaded from.
        stamp: when they came into force.

    Returns:
        The message (each set's ``xy`` a copy of its (K, 60, 2) float32 actor-frame array).
    """
    keys: dict[str, list[str]] = {}
    by_name: dict[str, TrajectorySet] = {}
    for key, s in sets.items():
        keys.setdefault(s.name, []).append(key)
        by_name.setdefault(s.name, s)
    digests = set_digests(sets)
    out = ServedSets(check_fields=True)
    out.header = Header(stamp=stamp, frame_id="")
    out.manifest_path = manifest_path
    listed = []
    for name, s in by_name.items():
        entry = ServedSet(check_fields=True)
        entry.name = name
        entry.sha256 = digests[name]
        entry.serve_keys = keys[name]
        traj = np.ascontiguousarray(s.trajectories, dtype=np.float32)
        entry.k = int(traj.shape[0])
        entry.num_steps = NUM_FUTURE_STEPS
        entry.step_period = step_period()
        xy = array.array("f")
        xy.frombytes(traj.reshape(-1).view(np.uint8).data)
        entry.xy = xy
        listed.append(entry)
    out.sets = listed
    return out
