"""What the node does, without ROS: classify a track state, place and prune the served set."""
