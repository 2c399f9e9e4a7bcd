"""Plain references and decoders the tests compare the fast message paths of anchor_msgs with.

- :func:`anchors_msg`, :func:`anchor_ids_msg`, :func:`anchor_cloud_msg`: the output messages
  of (K, 60, 2) float32 anchors and their (K,) ids, by numpy copies (the node wraps the
  buffers the DAC kernel's one pass writes instead; the node-latency bench's pre-session
  baseline uses these);
- :func:`pack_cloud_reference`: the cloud's point bytes by a numpy record array (what the
  numba packing kernel writes);
- :func:`cloud_to_arrays`: a cloud decoded back into anchors and ids;
- :func:`marker_array_reference`: the marker message built point by point (what
  ``MarkerArrayEncoder.encode`` splices from numpy).
"""

from __future__ import annotations

import array
from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import ColorRGBA, Float32MultiArray, Header, UInt32MultiArray
from visualization_msgs.msg import MarkerArray

from trajset_ros.core.array_types import NDArrayFloat32
from trajset_ros.core.constants import NUM_FUTURE_STEPS
from trajset_ros.core.errors import TrajsetError
from trajset_ros.ros.anchor_msgs import (
    anchor_ids_buffer_msg,
    anchors_buffer_msg,
    cloud_buffer_msg,
    line_list_marker,
)

_CLOUD_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("anchor_id", "<u4")])


def _check_anchors(anchors: NDArrayFloat32) -> NDArrayFloat32:
    if anchors.ndim != 3 or anchors.shape[1:] != (NUM_FUTURE_STEPS, 2):
        raise TrajsetError(
            f"anchors: expected shape (K, {NUM_FUTURE_STEPS}, 2), got {anchors.shape}"
        )
    return np.ascontiguousarray(anchors, dtype=np.float32)


def anchors_msg(anchors: NDArrayFloat32) -> Float32MultiArray:
    """(K, 60, 2) float32 anchors as ``~/output/anchors`` (a copy of their bytes)."""
    arr = _check_anchors(anchors)
    data = array.array("f")
    data.frombytes(arr.reshape(-1).view(np.uint8).data)
    return anchors_buffer_msg(data, int(arr.shape[0]))


def anchor_ids_msg(anchor_ids: Any) -> UInt32MultiArray:
    """(K,) indices as ``~/output/anchor_ids`` (a copy, as uint32)."""
    ids = np.ascontiguousarray(anchor_ids, dtype=np.uint32).reshape(-1)
    data = array.array("I")
    data.frombytes(ids.view(np.uint8).data)
    return anchor_ids_buffer_msg(data)


def anchor_cloud_msg(anchors: NDArrayFloat32, anchor_ids: Any, header: Header) -> PointCloud2:
    """(K, 60, 2) anchors and their (K,) ids as ``~/output/anchor_cloud`` (numpy packing)."""
    arr = _check_anchors(anchors)
    ids = np.ascontiguousarray(anchor_ids, dtype=np.uint32).reshape(-1)
    if ids.shape[0] != arr.shape[0]:
        raise TrajsetError(f"anchor_ids: {ids.shape[0]} ids for {arr.shape[0]} anchors")
    data = array.array("B", pack_cloud_reference(arr, ids))
    return cloud_buffer_msg(header, int(arr.shape[0]), data)


def pack_cloud_reference(anchors: NDArrayFloat32, anchor_ids: Any) -> bytes:
    """The cloud's point bytes of (K, 60, 2) anchors and their (K,) ids, by numpy."""
    k = anchors.shape[0]
    rec = np.empty((k, anchors.shape[1]), dtype=_CLOUD_DTYPE)
    rec["x"] = anchors[..., 0]
    rec["y"] = anchors[..., 1]
    rec["z"] = 0.0
    rec["anchor_id"] = np.asarray(anchor_ids, dtype=np.uint32)[:, None]
    return rec.tobytes()


def cloud_to_arrays(msg: PointCloud2) -> tuple[NDArrayFloat32, Any]:
    """A cloud decoded: ((K, 60, 2) float32 xy, (K,) uint32 ids) (any ``~/output/anchor_cloud``)."""
    rec = np.frombuffer(msg.data, dtype=_CLOUD_DTYPE).reshape(msg.height, msg.width)
    xy = np.stack([rec["x"], rec["y"]], axis=-1)
    ids = rec["anchor_id"][:, 0].copy() if msg.height else np.zeros(0, np.uint32)
    return xy, ids


def marker_array_reference(header: Header, ns: str, color: ColorRGBA, vertices: Any) -> MarkerArray:
    """The encoder's message built point by point (slow)."""
    pts = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(vertices)]
    return MarkerArray(markers=[line_list_marker(header, ns, color, pts)])
