"""trajset_ros: scene-specific anchor trajectory sets for motion forecasting.

The core modules (AV2 I/O, lane graph and scene classifier, geometry, samplers, metrics,
artifacts, drivable area) import no ROS. Only :mod:`trajset_ros.ros.node` and the bag tools
import rclpy.
"""

__version__ = "0.1.0"
