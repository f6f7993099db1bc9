<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pjm_youbot</name>
  <version>0.1.0</version>
  <description>
    Data-driven modelling and control of a KUKA youBot mobile manipulator: the pseudo-Jacobian-matrix
    (PJM) estimator with the generalized J_hat(0) initialization, a damped pseudo-inverse and a
    FREN-tuned proportional law (Morales-Diaz et al., 2023), a PyBullet simulator, rclpy nodes,
    rosbag recording and offline analysis.
  </description>
  <maintainer email="maintainers@users.noreply.pjmyoubot.example">pjm_youbot maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every package the code imports; test/test_package_xml.py keeps this list and the imports equal. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- imported where present (pjm_sim publishes /tf live); PyPI has no wheel: the recorder derives /tf then -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- rosdep has no key for the mcap library itself; this pip key installs it as its dependency -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- pjm sweep / init-study / tune need the optional `sweep` extra (dask[distributed], optuna, pandas,
       pyarrow): rosdep has no keys for most of it, so it comes from pip (setup.py, pjm_sim/extras.py) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-setuptools</test_depend>
  <test_depend>python3-wheel</test_depend>

  <export>
    <build_type>ament_python</build_type>
    <rosdoc2>rosdoc2.yaml</rosdoc2>
  </export>
</package>
