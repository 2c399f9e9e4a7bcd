"""The ROS-free rosbag2 layer: MCAP writer and reader, metadata, message definitions, info."""
