"""rosbag2 through rclpy: AV2 -> bag conversion, play, record, topic names, installed types."""
