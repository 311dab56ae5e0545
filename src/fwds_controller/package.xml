<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fwds_controller</name>
  <version>0.1.0</version>
  <description>ROS 2 node: one follower formation controller per node.</description>
  <maintainer email="fwds@example.com">fwds maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>fwds_kinematics</exec_depend>
  <exec_depend>fwds_sim</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
