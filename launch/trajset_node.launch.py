"""Launch trajset_node with the installed parameters file and a set folder.

``ros2 launch trajset_ros trajset_node.launch.py manifest_path:=/path/to/sets``
(``params_file:=...`` to use another parameters file). Installed by setup.py into
``share/trajset_ros/launch``; the parameters default to the installed
``share/trajset_ros/config/trajset_node.yaml``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = "trajset_ros"
CONFIG = os.path.join("config", "trajset_node.yaml")


def generate_launch_description() -> LaunchDescription:
    """The node, its parameters file and ``manifest_path`` from the launch arguments."""
    share = get_package_share_directory(PACKAGE)
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "manifest_path", description="manifest.json of a set folder, or the folder"
            ),
            DeclareLaunchArgument(
                "params_file",
                default_value=os.path.join(share, CONFIG),
                description="trajset_node parameters (YAML)",
            ),
            Node(
                package=PACKAGE,
                executable="trajset_node",
                name="trajset_node",
                output="screen",
                parameters=[
                    LaunchConfiguration("params_file"),
                    {"manifest_path": LaunchConfiguration("manifest_path")},
                ],
            ),
        ]
    )
