<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>umlm_ros</name>
  <version>0.1.0</version>
  <description>
    Kinematics, kinetostatics, planning and simulation of the UMLM mechanism, with a pure
    numpy/scipy model layer, a MuJoCo simulation layer and rclpy nodes on top.
  </description>
  <maintainer email="umlm@example.com">umlm_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- the markers node: the 3-D view for RViz and Foxglove -->
  <exec_depend>visualization_msgs</exec_depend>
  <!-- launch/suite.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- the phase machine (umlm_ros/model/phases.py): Debian/Ubuntu package python3-transitions -->
  <exec_depend>python3-transitions</exec_depend>

  <!--
    mujoco, rosbags and mcap are run-time dependencies (the sim/ layer, bag recording and
    bag_recover) but are deliberately NOT declared as exec_depend: rosdep has no key for mujoco
    on every platform, and
    the python3-rosbags key is missing or outdated on several distributions, so declaring them
    would make a workspace-wide `rosdep install` fail. Install them with pip instead:
      pip install mujoco==4.0.1 rosbags mcap   (the version the docs' figures were measured with)
    Once rosdep keys exist on all target platforms, add them here as exec_depend.
  -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
