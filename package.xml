<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fuzzy_yaw_ros</name>
  <version>0.1.0</version>
  <description>Interpretable fuzzy (Mamdani and Takagi-Sugeno) yaw correction from bounding-box geometry for UAV-follows-UGV, with an offline trainer for rosbag2/MCAP recordings.</description>
  <maintainer email="maintainers@users.noreply.fuzzyyawros.example">Fuzzyyawros maintainers</maintainer>
  <license>Apache-2.0</license>
  <author email="maintainers@users.noreply.fuzzyyawros.example">Fuzzyyawros maintainers</author>

  <!-- The node (fuzzy_yaw_ros/ros, fuzzy_yaw_ros/live.py, fuzzy_yaw_ros/core). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>vision_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- Lenses with distortion: OpenCV undistorts a box when it is installed (about 60 times
       cheaper per message than fuzzy_yaw_ros/core/undistort.py, the same iterations in numpy,
       which serves without it). Works with Ubuntu 24.04's 4.6 and with 5.x. -->
  <exec_depend>python3-opencv</exec_depend>
  <!-- launch/yaw_node.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- The trainer (fuzzy-yaw extract/fit/replay): recordings, progress, YAML metadata.
       mcap-ros2-support is the rosdistro key that brings the mcap reader. -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- lz4 and zstd (MCAP chunks, inflated with a size limit) have no rosdep key: they come
       with rosbags and mcap, which python3-rosbags-pip and mcap-ros2-support install. -->

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- The eval extra (pip install '.[eval]'): fuzzy-yaw benchmark's regression baselines
       and figures, and so the tests of the benchmark, fly and transfer. -->
  <test_depend>python3-sklearn</test_depend>
  <test_depend>python3-matplotlib</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
