"""AV2 I/O: vector maps, scenario files, focal tracks, dataset scans, sensor-log conversion."""
