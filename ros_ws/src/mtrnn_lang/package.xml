<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mtrnn_lang</name>
  <version>0.1.0</version>
  <description>Verb-noun command parser, Multiple Timescale RNN, training, controller and the mtrnn-lang CLI (Zhong et al., "Sensorimotor Input as a Language Generalisation Tool").</description>
  <maintainer email="maintainers@mtrnn-lang.invalid">mtrnn-lang maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>icub_sim_bridge</exec_depend>
  <exec_depend>som_codec</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- launch/graph.launch.py, on a full ROS install -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>std_srvs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
