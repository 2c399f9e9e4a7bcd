<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of trajset_ros (docs/node.md, "DDS profile"). trajset_ros.ros_env points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless the environment already names a profile.

  The node's outputs are multi-megabyte messages (a 5,000-anchor set: anchors 1.2 MB, cloud
  1.9 MB), sent as ~64 KB fragments through a 512 KB shared-memory segment. When a subscriber
  falls behind, a fragment can be lost and a RELIABLE writer repairs it only after its next
  heartbeat: 3 s by default, during which every later sample of that topic waits and KEEP_LAST
  queues overflow (bench/soak.py: one stall of 2.96 s, a missed answer). A 10 ms heartbeat
  bounds the repair to about one heartbeat, and readers acknowledge every 10 ms, so a reliable
  writer holds few unacknowledged multi-MB samples (at 50 ms, output depth 10 still dropped
  samples for a slow subscriber, and depth 30 let resident memory step up). rmw_fastrtps still
  applies each topic's ROS QoS (history, depth, reliability, durability) over this profile.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="trajset_default_data_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>10000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
