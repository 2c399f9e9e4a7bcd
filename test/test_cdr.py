"""Reproducible CDR (ros/bag/cdr.py): rclpy's bytes with the alignment padding zeroed.

The real fixture scene's messages, as ``bag from-av2`` writes them: each decodes (rclpy) to the
same message as rclpy's own bytes, differs from them only inside padding, and holds no nonzero
padding byte; two conversions of the scene give identical files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

from trajset_ros.bag.reader import open_bag
from trajset_ros.ros.bag.cdr import ORIGIN, padding, serialize
from trajset_ros.ros.bag.convert import collect_scenarios, convert_scene, read_scene, scene_messages
from trajset_ros.ros.bag.installed import message_class
from trajset_ros.ros.track_msgs import odometry_msg


def _check(msg: object) -> bytes:
    ours, theirs = serialize(msg), serialize_message(msg)
    assert len(ours) == len(theirs) and ours[:ORIGIN] == theirs[:ORIGIN]
    assert deserialize_message(ours, type(msg)) == msg
    pads = padding(msg, ours)
    inside = np.zeros(len(ours), dtype=bool)
    for start, n in pads:
        inside[start : start + n] = True
    a, b = np.frombuffer(ours, np.uint8), np.frombuffer(theirs, np.uint8)
    assert not ((a != b) & ~inside).any()  # only padding was touched
    assert not a[inside].any()  # and all of it is zero
    return ours


@pytest.mark.parametrize("track_id", ["a", "ab", "abc", "abcd", "138951"])
def test_odometry_padding_after_the_track_id_is_zero(track_id: str) -> None:
    msg = odometry_msg(track_id, 1_500_000_001, 1.0, 2.0, 0.3, vx=4.0)
    _check(msg)
    # the 8-byte pose after a string of any length: padding appears for some lengths
    assert sum(n for _, n in padding(msg, serialize(msg))) == -(16 + 4 + len(track_id) + 1) % 8


def test_nested_sequences_and_clouds() -> None:
    path = PathMsg(poses=[PoseStamped() for _ in range(3)])
    path.header.frame_id = "map"
    for i, p in enumerate(path.poses):
        p.header.frame_id = "m" * i
    _check(path)
    fields = [PointField(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
    cloud = PointCloud2(height=1, width=2, fields=fields, point_step=12, row_step=24)
    cloud.data = bytes(range(24))
    _check(cloud)
    _check(PointCloud2())  # empty sequences


def test_a_converted_scene_is_reproducible(fixture_scenario_dir: Path, tmp_path: Path) -> None:
    files = collect_scenarios([fixture_scenario_dir])[0]
    for _, _, data in scene_messages(read_scene(files)):
        assert data[:ORIGIN] == b"\x00\x01\x00\x00"
    first = convert_scene(files, tmp_path / "a")
    second = convert_scene(files, tmp_path / "b")
    assert first.read_bytes() == second.read_bytes()
    bag = open_bag(first, verify=True)
    for topic, _, data in bag.messages(list(bag.topics)):
        msg = deserialize_message(data, message_class(bag.topics[topic].type, topic))
        assert serialize(msg) == data  # padding already zero
