<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>jaw_lab</name>
  <version>0.1.0</version>
  <description>Simulated clinical experiments on a jaw after hemimandibulectomy: forward dynamics, inverse muscle-activation tracking (Stavness et al. 2010) and a ROS 2 node graph recorded to MCAP.</description>
  <maintainer email="jaw_lab@example.org">jaw_lab developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- Python dependencies with a rosdep key (rosdep/python.yaml; "-pip" keys install from PyPI). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-trimesh-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- pip-only (no rosdep key; install with pip install -r requirements.txt):
       pip-only: osqp daqp mcap zstandard fast-simplification ezc3d dask distributed pyarrow llvmlite foxglove-sdk -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
