"""Anchor messages filled from numpy equal the messages built field by field (rclpy CDR)."""

from __future__ import annotations

import array
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Float32MultiArray, Header, UInt32MultiArray
from visualization_msgs.msg import Marker, MarkerArray

from trajset_ros.dac.pose_kernel import place_kept
from trajset_ros.ros.anchor_msgs import (
    MarkerArrayEncoder,
    anchor_ids_buffer_msg,
    anchors_buffer_msg,
    anchors_from_msg,
    cloud_buffer_msg,
    line_list_points,
)
from trajset_ros.ros.reference import (
    anchor_cloud_msg,
    anchor_ids_msg,
    anchors_msg,
    cloud_to_arrays,
    marker_array_reference,
    pack_cloud_reference,
)

ENCODER = MarkerArrayEncoder()


def anchor_messages(
    local_set: np.ndarray,
    anchor_ids: np.ndarray,
    pose: tuple[float, float, float],
    placed: bool,
    header: Header,
    pool: Any = None,
    parts: int = 1,
) -> tuple[Float32MultiArray, PointCloud2]:
    """What the node publishes: the buffers of the DAC kernel's one pass, wrapped."""
    kept = place_kept(local_set, anchor_ids, pose, placed, cloud=True, pool=pool, parts=parts)
    m = int(kept.ids.shape[0])
    assert kept.cloud is not None
    return anchors_buffer_msg(kept.xy, m), cloud_buffer_msg(header, m, kept.cloud)


def _anchors(k: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(k, 60, 2)) * 50.0 + [-420.0, 1445.0]).astype(np.float32)


def _header(frame: str = "map", sec: int = 12, nanosec: int = 345) -> Header:
    h = Header(frame_id=frame)
    h.stamp.sec, h.stamp.nanosec = sec, nanosec
    return h


@given(k=st.integers(0, 30), seed=st.integers(0, 1000))
@settings(max_examples=25, deadline=None)
def test_anchors_msg_layout_and_roundtrip(k: int, seed: int) -> None:
    a = _anchors(k, seed)
    msg = deserialize_message(serialize_message(anchors_msg(a)), Float32MultiArray)
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [
        ("anchor", k, k * 120),
        ("step", 60, 120),
        ("xy", 2, 2),
    ]
    assert msg.layout.data_offset == 0
    assert list(msg.data) == a.reshape(-1).tolist()  # the slow way: per element
    np.testing.assert_array_equal(anchors_from_msg(msg), a)


def test_anchor_ids_msg() -> None:
    ids = np.array([0, 3, 7, 4_000_000_000], dtype=np.int64)
    msg = deserialize_message(serialize_message(anchor_ids_msg(ids)), UInt32MultiArray)
    assert list(msg.data) == ids.tolist()
    assert [(d.label, d.size) for d in msg.layout.dim] == [("anchor", 4)]


def test_anchor_ids_buffer_msg_keeps_the_buffer_it_is_given() -> None:
    ids = array.array("I", [5, 1, 4_000_000_000])
    msg = anchor_ids_buffer_msg(ids)
    assert msg.data is ids  # no copy: the node hands the AnchorSet's own buffer
    back = deserialize_message(serialize_message(msg), UInt32MultiArray)
    assert list(back.data) == list(ids) and [(d.label, d.size) for d in back.layout.dim] == [
        ("anchor", 3)
    ]


@given(k=st.integers(0, 25), seed=st.integers(0, 1000))
@settings(max_examples=25, deadline=None)
def test_cloud_bytes_equal_numpy_reference(k: int, seed: int) -> None:
    a = _anchors(k, seed)
    ids = np.sort(np.random.default_rng(seed).choice(10_000, size=k, replace=False))
    # the node's cloud, written by the DAC kernel's pass (kept in the actor frame: as they are)
    every = np.arange(k, dtype=np.uint32)
    _, node_cloud = anchor_messages(a, every, (0.0, 0.0, 0.0), False, _header())
    assert bytes(node_cloud.data) == pack_cloud_reference(a, every)
    msg = anchor_cloud_msg(a, ids, _header())
    back = deserialize_message(serialize_message(msg), PointCloud2)
    assert (back.height, back.width, back.point_step, back.row_step) == (k, 60, 16, 960)
    assert [(f.name, f.offset, f.datatype, f.count) for f in back.fields] == [
        ("x", 0, PointField.FLOAT32, 1),
        ("y", 4, PointField.FLOAT32, 1),
        ("z", 8, PointField.FLOAT32, 1),
        ("anchor_id", 12, PointField.UINT32, 1),
    ]
    assert back.header.stamp.sec == 12 and back.header.stamp.nanosec == 345
    assert back.header.frame_id == "map" and back.is_dense and not back.is_bigendian
    xy, got_ids = cloud_to_arrays(back)
    np.testing.assert_array_equal(xy, a)
    np.testing.assert_array_equal(got_ids, ids)
    if k:  # every point of a row carries its anchor's id
        words = np.frombuffer(bytes(back.data), dtype="<u4").reshape(k, 60, 4)
        assert (words[:, :, 3] == ids[:, None]).all()
        assert (words[:, :, 2].view("<f4") == 0.0).all()  # z


def _rviz_xyz_transformer_accepts(msg: PointCloud2) -> bool:
    """RViz's XYZ transformer (rviz_default_plugins, point_cloud_transformers.cpp).

    ``XYZPCTransformer::supports`` needs fields x, y and z with x FLOAT32; ``transform`` reads
    three float32 at their offsets in each point (checked here for all three, aligned, inside
    the point), rows of ``point_step * width`` bytes, little endian.
    """
    fields = {f.name: f for f in msg.fields}
    if not all(n in fields for n in ("x", "y", "z")):
        return False
    if any(fields[n].datatype != PointField.FLOAT32 or fields[n].count != 1 for n in "xyz"):
        return False
    offsets = [fields[n].offset for n in "xyz"]
    return (
        all(o % 4 == 0 and o + 4 <= msg.point_step for o in offsets)
        and msg.row_step == msg.point_step * msg.width
        and len(msg.data) == msg.row_step * msg.height
        and not msg.is_bigendian
    )


def test_cloud_has_the_fields_rviz_xyz_transformer_requires() -> None:
    a = _anchors(5)
    _, cloud = anchor_messages(a, np.arange(5), (10.0, -3.0, 0.4), True, _header())
    back = deserialize_message(serialize_message(cloud), PointCloud2)
    assert _rviz_xyz_transformer_accepts(back)
    fields = {f.name: (f.offset, f.datatype) for f in back.fields}
    assert fields["x"] == (0, PointField.FLOAT32) and fields["y"] == (4, PointField.FLOAT32)
    assert fields["z"] == (8, PointField.FLOAT32)
    assert fields["anchor_id"] == (12, PointField.UINT32)
    # The check can fail: the cloud of before (x, y and anchor_id in 12-byte points) is refused.
    old = PointCloud2(height=1, width=1, point_step=12, row_step=12, data=bytes(12))
    old.fields = [
        PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
        PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
        PointField(name="anchor_id", offset=8, datatype=PointField.UINT32, count=1),
    ]
    assert not _rviz_xyz_transformer_accepts(old)


def test_cloud_rejects_mismatched_ids() -> None:
    import pytest

    from trajset_ros.core.errors import TrajsetError

    with pytest.raises(TrajsetError, match="anchor_ids"):
        anchor_cloud_msg(_anchors(3), np.arange(2), _header())


def test_line_list_vertices_pair_consecutive_steps() -> None:
    a = _anchors(4)
    v = line_list_points(a, max_anchors=3)
    assert v.shape == (3 * 59 * 2, 3)
    seg = v.reshape(3, 59, 2, 3)
    np.testing.assert_array_equal(seg[:, :, 0, :2], a[:3, :-1].astype(np.float64))
    np.testing.assert_array_equal(seg[:, :, 1, :2], a[:3, 1:].astype(np.float64))
    assert (seg[..., 2] == 0).all()


@given(
    frame=st.text(min_size=0, max_size=12),
    ns=st.text(min_size=0, max_size=20),
    n_anchors=st.integers(0, 3),
    sec=st.integers(0, 2**31 - 1),
)
@settings(max_examples=40, deadline=None)
def test_marker_bytes_deserialize_to_the_marker_built_point_by_point(
    frame: str, ns: str, n_anchors: int, sec: int
) -> None:
    a = _anchors(3, seed=sec % 97)
    header = _header(frame, sec=sec, nanosec=sec % 1_000_000_000)
    color = ColorRGBA(r=1.0, g=0.5, b=0.25, a=0.75)  # exact in float32
    vertices = line_list_points(a, n_anchors)
    raw = ENCODER.encode(header, ns, color, vertices)
    got = deserialize_message(raw, MarkerArray)
    cut = Header(stamp=header.stamp, frame_id=frame.split("\x00", 1)[0])
    want = marker_array_reference(cut, ns.split("\x00", 1)[0], color, vertices)
    assert got == want
    (marker,) = got.markers
    assert marker.type == Marker.LINE_LIST and marker.action == Marker.ADD
    assert len(marker.points) == 2 * 59 * n_anchors
    if n_anchors:
        assert marker.points[1].x == float(a[0, 1, 0]) and marker.points[1].y == float(a[0, 1, 1])


@given(
    k=st.integers(1, 40),
    seed=st.integers(0, 1000),
    x=st.floats(-3000, 3000),
    y=st.floats(-3000, 3000),
    yaw=st.floats(-3.2, 3.2),
    placed=st.booleans(),
)
@settings(max_examples=30, deadline=None)
def test_fused_messages_equal_the_messages_of_the_placed_anchors(
    k: int, seed: int, x: float, y: float, yaw: float, placed: bool
) -> None:
    from trajset_ros.dac.placement import place_set

    local = (np.random.default_rng(seed).normal(size=(k, 60, 2)) * 20).astype(np.float32)
    ids = np.flatnonzero(np.random.default_rng(seed + 1).random(k) < 0.6).astype(np.uint32)
    want = place_set(local[ids], x, y, yaw) if placed else local[ids]
    a, c = anchor_messages(local, ids, (x, y, yaw), placed, _header())
    ref_a, ref_c = anchors_msg(want), anchor_cloud_msg(want, ids, _header())
    assert a.data == ref_a.data and a.layout == ref_a.layout
    assert c == ref_c


def test_split_filling_equals_one_pass() -> None:
    from trajset_ros.core.kernel_threads import kernel_pool

    local = (np.random.default_rng(3).normal(size=(3000, 60, 2)) * 20).astype(np.float32)
    ids = np.flatnonzero(np.random.default_rng(4).random(3000) < 0.7).astype(np.uint32)
    pose = (12.5, -40.25, 0.7)
    a1, c1 = anchor_messages(local, ids, pose, True, _header())
    pool = kernel_pool(3)
    try:
        a3, c3 = anchor_messages(local, ids, pose, True, _header(), pool=pool, parts=3)
    finally:
        assert pool is not None
        pool.shutdown()
    assert a3.data == a1.data and a3.layout == a1.layout
    assert c3 == c1


def test_anchor_set_msg_carries_the_answer_and_the_same_anchors() -> None:
    from trajset_msgs.msg import AnchorSet

    from trajset_ros.ros.anchor_msgs import anchor_set_msg
    from trajset_ros.serve.result import AnchorResult

    local = _anchors(20, seed=5)
    ids = np.array([1, 4, 7, 19], dtype=np.uint32)
    pose = (-420.5, 1445.25, 2.1)
    kept = place_kept(local, ids, pose, True)
    xy = kept.xy
    assert kept.cloud is None
    a, _ = anchor_messages(local, ids, pose, True, _header())
    assert xy == a.data  # the same placement with or without the cloud
    result = AnchorResult(
        track_id="138951",
        stamp_ns=12 * 10**9 + 345,
        valid=True,
        reason=None,
        scene_type="unknown",
        cluster="all",
        set_name="all_rids_k20",
        k_total=20,
        anchor_ids=ids,
        local_set=local,
        pose=pose,
        placed=True,
        frame_id="map",
        dac=0.2,
        scene=None,
        map_id="m",
        seconds=0.0,
        xy=xy,
    )
    back = deserialize_message(serialize_message(anchor_set_msg(result, _header())), AnchorSet)
    assert (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id) == (
        12,
        345,
        "map",
    )
    assert (back.track_id, back.scene_type, back.cluster, back.set_name) == (
        "138951",
        "unknown",
        "all",
        "all_rids_k20",
    )
    assert back.k_total == 20 and list(back.anchor_ids) == [1, 4, 7, 19]
    assert back.num_steps == 60 and back.dac == np.float32(0.2) and not back.dac_fallback
    got = np.frombuffer(back.xy, np.float32).reshape(-1, back.num_steps, 2)
    np.testing.assert_array_equal(got, anchors_from_msg(a))
