<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trajset_ros</name>
  <version>0.1.0</version>
  <description>Scene-specific anchor trajectory sets for motion forecasting (Argoverse 2): an offline set builder and an online ROS 2 node that serves the matching set, placed and pruned for driving-area compliance.</description>
  <maintainer email="trajset@example.com">trajset_ros developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>python3-setuptools</buildtool_depend>

  <!-- ROS packages the node, the bag tools and the launch file import. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>trajset_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- unique DDS domains of tests, benchmarks and the demo (trajset_ros.ros.env) -->
  <exec_depend>domain_coordinator</exec_depend>

  <!-- Python libraries with a rosdep key. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-networkx</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- the kmeans peer sampler (trajset_ros/sets/kmeans.py) -->
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-orjson</exec_depend>
  <!-- pip only (no rosdep key; installed from requirements.txt / requirements-av2.txt):
       pip: av2 mcap mcap_ros2 rosbags pyarrow dask distributed lz4 zstandard -->

  <test_depend>python3-pytest</test_depend>
  <!-- test/support/fuzz.py (the hostile-input strategies test/test_fuzz.py and bench/fuzz.py
       share; not in the wheel) -->
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-psutil</test_depend>
  <test_depend>python3-pil</test_depend>
  <test_depend>lifecycle_msgs</test_depend>
  <test_depend>ament_index_python</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
