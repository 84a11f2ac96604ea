<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>i2c_ros</name>
  <version>0.1.0</version>
  <description>Input inference for control (i2c): trajectory optimisation as approximate inference, with the expert linear-Gaussian controller, adaptive risk and covariance control, as a ROS 2 planner and simulator.</description>
  <!-- The address is a placeholder (the reserved .invalid domain): set a real one, the same
       as setup.py's maintainer_email, before publishing. -->
  <maintainer email="dev@i2c-ros.invalid">i2c_ros developers</maintainer>
  <license file="LICENSE">MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- Also from PyPI (no rosdep keys): numba, mcap, mcap-ros2-support; see requirements/base.txt. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
