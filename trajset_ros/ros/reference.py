"""Plain references and decoders the tests compare the fast message paths of anchor_msgs with.

- :func:`pack_cloud_reference`: the cloud's point bytes by a numpy record array (what the
  numba packing kernel writes);
- :func:`cloud_to_arrays`: a cloud decoded back into anchors and ids;
- :func:`marker_array_reference`: the marker message built point by point (what
  ``MarkerArrayEncoder.encode`` splices from numpy).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import MarkerArray

from trajset_ros.core.array_types import NDArrayFloat32
from trajset_ros.ros.anchor_msgs import line_list_marker

_CLOUD_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("anchor_id", "<u4")])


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
    """Inverse of ``anchor_cloud_msg``: ((K, 60, 2) float32 xy, (K,) uint32 ids)."""
    rec = np.frombuffer(msg.data, dtype=_CLOUD_DTYPE).reshape(msg.height, msg.width)
    xy = np.stack([rec["x"], rec["y"]], axis=-1)
    ids = rec["anchor_id"][:, 0].copy() if msg.height else np.zeros(0, np.uint32)
    return xy, ids


def marker_array_reference(header: Header, ns: str, color: ColorRGBA, vertices: Any) -> MarkerArray:
    """The encoder's message built point by point (slow)."""
    pts = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(vertices)]
    return MarkerArray(markers=[line_list_marker(header, ns, color, pts)])
