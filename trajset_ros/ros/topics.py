"""The node's topic contract: names (relative to the node) and message types (SPEC section 6).

The node, :mod:`trajset_ros.ros.client` and the benchmarks name topics from here; the QoS of
each topic is in :mod:`trajset_ros.ros.qos`.
"""

from __future__ import annotations

from typing import Any, Final

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float32MultiArray, String, UInt32MultiArray
from visualization_msgs.msg import MarkerArray

NODE_NAME: Final[str] = "trajset_node"
INPUT_MAP: Final[str] = "input/vector_map"
INPUT_TRACK: Final[str] = "input/focal_track"
OUTPUT_ANCHORS: Final[str] = "anchors"
OUTPUT_CLOUD: Final[str] = "anchor_cloud"
OUTPUT_IDS: Final[str] = "anchor_ids"
OUTPUT_MARKERS: Final[str] = "markers"
OUTPUT_SCENE: Final[str] = "scene"
OUTPUTS: Final[tuple[str, ...]] = (
    OUTPUT_ANCHORS,
    OUTPUT_CLOUD,
    OUTPUT_IDS,
    OUTPUT_MARKERS,
    OUTPUT_SCENE,
)
"""The outputs, under ``~/output/``."""
OUTPUT_TYPES: Final[dict[str, Any]] = {
    OUTPUT_ANCHORS: Float32MultiArray,
    OUTPUT_CLOUD: PointCloud2,
    OUTPUT_IDS: UInt32MultiArray,
    OUTPUT_MARKERS: MarkerArray,
    OUTPUT_SCENE: String,
}
TOPIC_DIAGNOSTICS: Final[str] = "/diagnostics"
DIAGNOSTICS_TYPE: Final[Any] = DiagnosticArray


def private(name: str) -> str:
    """The node-private form of a topic (``~/input/...``) for the node's own endpoints."""
    return f"~/{name}"


def output_topic(name: str) -> str:
    """``output/<name>`` of one output (relative to the node)."""
    return f"output/{name}"


def absolute(target: str, name: str) -> str:
    """The topic ``name`` (relative to the node) of the node named ``target`` (``/ns/node``)."""
    return f"{target.rstrip('/')}/{name}"
