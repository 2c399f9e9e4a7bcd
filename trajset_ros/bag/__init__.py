"""rosbag2-compatible MCAP: definitions, writer/reader, conversion, play, record."""
