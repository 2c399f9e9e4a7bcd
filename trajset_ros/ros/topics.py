"""The node's topic and service contract: names (relative to the node) and types (SPEC section 6).

The node, :mod:`trajset_ros.ros.client` and the benchmarks name topics from here; the QoS of
each topic is in :mod:`trajset_ros.ros.qos`. Every per-answer output (:data:`LAZY_OUTPUTS`: the
compact ``anchor_selection``, ``anchor_set`` and the others) is built and published only while
it has a subscriber. ``sets`` (the served sets, latched) is published once per
manifest.
"""

from __future__ import annotations

from typing import Any, Final

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float32MultiArray, String, UInt32MultiArray
from trajset_msgs.msg import AnchorSelection, AnchorSet, ServedSets
from trajset_msgs.srv import GetAnchorSelection, GetAnchorSet
from visualization_msgs.msg import MarkerArray

NODE_NAME: Final[str] = "trajset_node"
INPUT_MAP: Final[str] = "input/vector_map"
INPUT_TRACK: Final[str] = "input/focal_track"
OUTPUT_ANCHOR_SET: Final[str] = "anchor_set"
OUTPUT_SELECTION: Final[str] = "anchor_selection"
OUTPUT_SETS: Final[str] = "sets"
OUTPUT_ANCHORS: Final[str] = "anchors"
OUTPUT_CLOUD: Final[str] = "anchor_cloud"
OUTPUT_IDS: Final[str] = "anchor_ids"
OUTPUT_MARKERS: Final[str] = "markers"
OUTPUT_SCENE: Final[str] = "scene"
OUTPUTS: Final[tuple[str, ...]] = (
    OUTPUT_SELECTION,
    OUTPUT_ANCHOR_SET,
    OUTPUT_ANCHORS,
    OUTPUT_CLOUD,
    OUTPUT_IDS,
    OUTPUT_MARKERS,
    OUTPUT_SCENE,
)
"""The per-answer outputs, under ``~/output/``."""
LAZY_OUTPUTS: Final[tuple[str, ...]] = OUTPUTS
"""The outputs built and published only while subscribed: all of them."""
OUTPUT_TYPES: Final[dict[str, Any]] = {
    OUTPUT_SELECTION: AnchorSelection,
    OUTPUT_ANCHOR_SET: AnchorSet,
    OUTPUT_ANCHORS: Float32MultiArray,
    OUTPUT_CLOUD: PointCloud2,
    OUTPUT_IDS: UInt32MultiArray,
    OUTPUT_MARKERS: MarkerArray,
    OUTPUT_SCENE: String,
}
SETS_TYPE: Final[Any] = ServedSets
SERVICE_GET_ANCHOR_SET: Final[str] = "get_anchor_set"
SERVICE_TYPE: Final[Any] = GetAnchorSet
SERVICE_GET_ANCHOR_SELECTION: Final[str] = "get_anchor_selection"
SELECTION_SERVICE_TYPE: Final[Any] = GetAnchorSelection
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
