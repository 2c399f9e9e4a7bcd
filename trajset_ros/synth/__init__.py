"""Synthetic AV2 motion-forecasting scenarios (maps, focal maneuvers, agents), core, no ROS.

``generate_scene(seed, index)`` builds one scene; ``write_scene`` writes it in the AV2 dataset
layout; ``generate_dataset(out, n, seed, workers)`` writes many. See docs/synthetic.md.
"""

from trajset_ros.synth.dataset import WrittenScene, generate_dataset, write_scene
from trajset_ros.synth.focal_plan import MANEUVERS
from trajset_ros.synth.scene import SyntheticScene, generate_scene, scenario_uuid

__all__ = [
    "MANEUVERS",
    "SyntheticScene",
    "WrittenScene",
    "generate_dataset",
    "generate_scene",
    "scenario_uuid",
    "write_scene",
]
