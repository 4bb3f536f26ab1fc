<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>som_codec</name>
  <version>0.1.0</version>
  <description>Self-Organizing Maps that turn command, vision and motor values into sparse codes and back, the 43-number time step layout, and the codec nodes.</description>
  <maintainer email="maintainers@mtrnn-lang.invalid">mtrnn-lang maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>icub_sim_bridge</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
