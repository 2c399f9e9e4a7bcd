"""The ROS shell: message conversion and bag tools (with the node, the only rclpy users)."""
