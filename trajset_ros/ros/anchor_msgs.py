"""Anchor sets as ROS messages, filled from numpy without per-element Python (SPEC section 6).

Messages are made with ``check_fields=True``: with rclpy's default (no field checks) the
``array.array`` setters copy the buffer; with checks on they keep it after a typecode check.

- :func:`anchor_set_msg`: ``trajset_msgs/AnchorSet``, the primary output, around the answer's
  ``xy`` buffer (``AnchorResult.xy``: the kept anchors written by the DAC kernel's pass,
  ``trajset_ros.dac.pose_kernel``).
- :func:`anchors_buffer_msg`: ``std_msgs/Float32MultiArray`` around an answer's ``xy`` buffer,
  layout dims ``anchor`` (K kept), ``step`` (60), ``xy`` (2).
- :func:`cloud_buffer_msg`: ``sensor_msgs/PointCloud2`` of height K and width 60 around an
  answer's ``cloud`` buffer, fields ``x``, ``y``, ``z`` (float32, z = 0: RViz's XYZ transformer
  needs all three) and ``anchor_id`` (uint32), 16-byte points written by the DAC kernel's pass.
- :func:`anchor_ids_buffer_msg`: ``std_msgs/UInt32MultiArray`` of each kept anchor's index in
  its set, around the ``AnchorSet``'s own buffer.

The plain encoders of (K, 60, 2) arrays that the tests and the pre-session bench baseline
compare with are in ``trajset_ros.ros.reference``.
- :func:`scene_msg`: ``std_msgs/String``, the answer's JSON document.
- :class:`MarkerArrayEncoder`: ``visualization_msgs/MarkerArray`` with one ``LINE_LIST`` marker,
  produced as serialized CDR bytes (``Publisher.publish`` accepts them). A ``Marker``'s points
  are ``geometry_msgs/Point`` objects, so a message object would cost one Python object per
  point; instead the marker without points is serialized by rclpy and the points block
  (``uint32`` count, alignment, then ``x, y, z`` float64 triples) is spliced in from numpy.
  Tests deserialize the bytes with rclpy and compare them with the marker built point by point
  (``trajset_ros.ros.reference``).
"""

from __future__ import annotations

import array
import struct
from typing import Any, Final

import numpy as np
import orjson
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from numba import njit
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import (
    ColorRGBA,
    Float32MultiArray,
    Header,
    MultiArrayDimension,
    String,
    UInt32MultiArray,
)
from trajset_msgs.msg import AnchorSet
from visualization_msgs.msg import Marker, MarkerArray

from trajset_ros.core.array_types import NDArrayFloat32
from trajset_ros.core.constants import (
    NUM_FUTURE_STEPS,
    SCENE_INTERSECTION,
    SCENE_NON_INTERSECTION,
)
from trajset_ros.core.errors import ArgumentError
from trajset_ros.core.stamps import split_ns
from trajset_ros.dac.pose_kernel import CLOUD_POINT_STEP
from trajset_ros.ros.selection_msgs import XY_UNIT, fill_answer, step_period
from trajset_ros.serve.result import AnchorResult

CLOUD_FIELDS: Final[tuple[tuple[str, int, int], ...]] = (
    ("x", 0, PointField.FLOAT32),
    ("y", 4, PointField.FLOAT32),
    ("z", 8, PointField.FLOAT32),
    ("anchor_id", 12, PointField.UINT32),
)
MARKER_NS_PREFIX: Final[str] = "trajset/"
MARKER_LINE_WIDTH_M: Final[float] = 0.05
MARKER_LIFETIME_NS: Final[int] = 500_000_000
SCENE_COLORS: Final[dict[str, tuple[float, float, float, float]]] = {
    SCENE_INTERSECTION: (1.0, 0.55, 0.0, 0.6),
    SCENE_NON_INTERSECTION: (0.1, 0.75, 0.3, 0.6),
}
UNKNOWN_COLOR: Final[tuple[float, float, float, float]] = (0.6, 0.6, 0.6, 0.6)
_CDR_LE_HEADER: Final[bytes] = b"\x00\x01"
_CDR_ORIGIN: Final[int] = 4  # CDR alignment counts from the end of the encapsulation header


def anchors_from_msg(msg: Float32MultiArray) -> NDArrayFloat32:
    """Inverse of :func:`anchors_buffer_msg` for consumers and tests: (K, 60, 2) float32.

    Raises:
        ValueError: a layout other than ``anchor`` x ``step`` x ``xy``.
    """
    dims = [(d.label, int(d.size)) for d in msg.layout.dim]
    if [d[0] for d in dims] != ["anchor", "step", "xy"] or dims[1][1] != NUM_FUTURE_STEPS:
        raise ArgumentError("anchors", f"unexpected layout {dims}")
    flat = np.frombuffer(msg.data, dtype=np.float32)
    return flat.reshape(dims[0][1], NUM_FUTURE_STEPS, 2)


def anchor_ids_buffer_msg(ids: array.array[int]) -> UInt32MultiArray:
    """``~/output/anchor_ids`` around a ``uint32`` buffer, e.g. an ``AnchorSet.anchor_ids``.

    Args:
        ids: (M,) ``array.array('I')`` of each kept anchor's index in its set (kept, not
            copied: the node hands the one its ``AnchorSet`` carries).

    Returns:
        The message.
    """
    msg = UInt32MultiArray(check_fields=True)  # setter keeps our buffer
    msg.layout.dim = [MultiArrayDimension(label="anchor", size=len(ids), stride=len(ids))]
    msg.data = ids
    return msg


def anchors_buffer_msg(xy: array.array[float], m: int) -> Float32MultiArray:
    """``~/output/anchors`` around an answer's ``xy`` buffer (``m`` anchors)."""
    t = NUM_FUTURE_STEPS
    msg = Float32MultiArray(check_fields=True)  # setter keeps our buffer
    msg.layout.dim = [
        MultiArrayDimension(label="anchor", size=m, stride=m * t * 2),
        MultiArrayDimension(label="step", size=t, stride=t * 2),
        MultiArrayDimension(label="xy", size=2, stride=2),
    ]
    msg.data = xy
    return msg


def cloud_buffer_msg(header: Header, m: int, points: array.array[int]) -> PointCloud2:
    """``~/output/anchor_cloud`` around an answer's ``cloud`` buffer (``m`` anchors)."""
    return _cloud_shell(header, m, NUM_FUTURE_STEPS, points)


def anchor_set_msg(result: AnchorResult, header: Header) -> AnchorSet:
    """``~/output/anchor_set`` (``trajset_msgs/AnchorSet``) of one answer.

    Args:
        result: the service's answer (a rejected one gives an empty set: ``k_total`` 0,
            ``set_name`` and ``cluster`` empty, ``scene_type`` ``unknown``).
        header: the input's stamp and the output frame.

    Returns:
        The message (its ``xy`` keeps the answer's ``xy`` buffer).
    """
    msg: AnchorSet = fill_answer(AnchorSet(check_fields=True), result, header)
    msg.num_steps = NUM_FUTURE_STEPS
    msg.step_period = step_period()
    msg.xy_unit = XY_UNIT
    msg.xy = result.xy  # kept, not copied (check_fields)
    msg.dac_fallback = bool(result.dac_fallback)
    return msg


def _cloud_shell(header: Header, k: int, t: int, data: array.array[int]) -> PointCloud2:
    msg = PointCloud2(check_fields=True)  # setter keeps our buffer
    msg.header = header
    msg.height = k
    msg.width = t
    msg.fields = [
        PointField(name=name, offset=offset, datatype=dtype, count=1)
        for name, offset, dtype in CLOUD_FIELDS
    ]
    msg.is_bigendian = False
    msg.point_step = CLOUD_POINT_STEP
    msg.row_step = CLOUD_POINT_STEP * t
    msg.is_dense = True
    msg.data = data
    return msg


@njit(cache=True)
def _line_list(anchors: Any, a: int, out: Any) -> None:  # pragma: no cover
    t_steps = anchors.shape[1]
    for i in range(a):
        for t in range(t_steps - 1):
            k = 2 * (i * (t_steps - 1) + t)
            out[k, 0] = anchors[i, t, 0]
            out[k, 1] = anchors[i, t, 1]
            out[k, 2] = 0.0
            out[k + 1, 0] = anchors[i, t + 1, 0]
            out[k + 1, 1] = anchors[i, t + 1, 1]
            out[k + 1, 2] = 0.0


def line_list_points(anchors: NDArrayFloat32, max_anchors: int) -> Any:
    """LINE_LIST vertices of the first ``max_anchors`` anchors: (A * 59 * 2, 3) float64.

    Each anchor contributes the segments (p_t, p_t+1), t = 0..58, at z = 0 (numba, one pass).

    Args:
        anchors: (K, 60, 2) anchors.
        max_anchors: cap on the anchors drawn (the set's order: for the greedy samplers, the
            first anchors are the most representative).

    Returns:
        (P, 3) float64 vertices, P = 2 * 59 * min(K, max_anchors).
    """
    arr = np.ascontiguousarray(anchors)
    a = min(int(arr.shape[0]), max(0, int(max_anchors)))
    t = int(arr.shape[1])
    out = np.empty((2 * a * (t - 1), 3), dtype=np.float64)
    if a:
        _line_list(arr, a, out)
    return out


def line_list_marker(header: Header, ns: str, color: ColorRGBA, points: list[Point]) -> Marker:
    """The node's LINE_LIST marker (id 0, lifetime 0.5 s) with the given points."""
    m = Marker()
    m.header = header
    m.ns = ns
    m.id = 0
    m.type = Marker.LINE_LIST
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = MARKER_LINE_WIDTH_M
    m.color = color
    m.lifetime = Duration(sec=0, nanosec=MARKER_LIFETIME_NS)
    m.frame_locked = False
    m.points = points
    return m


def marker_color(scene_type: str) -> ColorRGBA:
    """The marker color of a scene type (grey for ``unknown``)."""
    r, g, b, a = SCENE_COLORS.get(scene_type, UNKNOWN_COLOR)
    return ColorRGBA(r=r, g=g, b=b, a=a)


def scene_msg(result: AnchorResult, latency_s: float) -> String:
    """``~/output/scene``: the answer's JSON document (docs/node.md lists the keys).

    Args:
        result: the service's answer.
        latency_s: callback entry to now (every anchor output already published).

    Returns:
        The message.
    """
    scene = result.scene
    sec, nanosec = split_ns(result.stamp_ns)
    doc = {
        "track_id": result.track_id,
        "stamp": {"sec": sec, "nanosec": nanosec},
        "valid": result.valid,
        "reason": result.reason,
        "scene_type": result.scene_type,
        "cluster": result.cluster if result.valid else "",
        "set_name": result.set_name,
        "k_total": result.k_total,
        "k_kept": result.k_kept,
        "dac": result.dac,
        "dac_fallback": result.dac_fallback,
        "dac_mode": result.dac_mode,
        "latency_ms": latency_s * 1e3,
        "frame_id": result.frame_id if result.valid else None,
        "map_id": result.map_id,
        "source_lane": scene.source_lane if scene is not None else None,
        "num_goal_lanes": len(scene.goal_lanes) if scene is not None else 0,
    }
    return String(data=orjson.dumps(doc).decode())


class MarkerArrayEncoder:
    """Serialized ``MarkerArray`` bytes of one LINE_LIST marker, points spliced from numpy.

    The marker is first serialized by rclpy without points; the points count sits at an offset
    computed from the field layout (:meth:`points_count_offset`); the fields after it (empty
    colors, texture, uv coordinates, strings, mesh) need at most 4-byte alignment, so they are
    kept as serialized when the 8-aligned points block is spliced in.
    """

    @staticmethod
    def points_count_offset(frame_id: str, ns: str) -> int:
        """Byte offset of the points count in a serialized one-marker ``MarkerArray``.

        The fields before ``points`` (CDR, little endian, alignment from the end of the 4-byte
        encapsulation header): markers count, header (stamp, frame_id), ns, id, type, action,
        pose (7 float64), scale (3 float64), color (4 float32), lifetime, frame_locked.

        Args:
            frame_id: the header's frame id.
            ns: the marker namespace.

        Returns:
            The absolute offset of the uint32 points count.
        """

        def align(pos: int, n: int) -> int:
            return pos + (-pos) % n

        pos = 4 + 8  # markers count, stamp (positions relative to the CDR origin)
        pos += 4 + len(frame_id.encode()) + 1
        pos = align(pos, 4) + 4 + len(ns.encode()) + 1
        pos = align(pos, 4) + 12  # id, type, action
        pos = align(pos, 8) + 10 * 8  # pose, scale
        pos += 16 + 8 + 1  # color, lifetime, frame_locked
        return align(pos, 4) + _CDR_ORIGIN

    def _serialize_template(
        self, header: Header, ns: str, color: ColorRGBA, points: list[Point]
    ) -> bytes:
        out: bytes = serialize_message(
            MarkerArray(markers=[line_list_marker(header, ns, color, points)])
        )
        return out

    def encode(self, header: Header, ns: str, color: ColorRGBA, vertices: Any) -> bytes:
        """Serialized ``MarkerArray`` with one LINE_LIST marker.

        Args:
            header: stamp and frame of the marker.
            ns: marker namespace (one per track).
            color: line color.
            vertices: (P, 3) float64 LINE_LIST vertices (P even).

        Returns:
            CDR bytes, publishable with ``Publisher.publish``.
        """
        pts = np.ascontiguousarray(vertices, dtype="<f8").reshape(-1, 3)
        # CDR strings end at the first NUL: cut there so the layout below stays exact.
        ns = ns.split("\x00", 1)[0]
        if "\x00" in header.frame_id:
            header = Header(stamp=header.stamp, frame_id=header.frame_id.split("\x00", 1)[0])
        raw = self._serialize_template(header, ns, color, [])
        if raw[:2] != _CDR_LE_HEADER:
            raise RuntimeError("unexpected CDR encapsulation from rclpy serialization")
        off = self.points_count_offset(header.frame_id, ns)
        if raw[off : off + 4] != b"\x00\x00\x00\x00":
            raise RuntimeError("could not locate the points field of the serialized marker")
        n = int(pts.shape[0])
        if n == 0:
            return raw
        pad = (-(off + 4 - _CDR_ORIGIN)) % 8
        return b"".join((raw[:off], struct.pack("<I", n), b"\x00" * pad, pts.data, raw[off + 4 :]))
