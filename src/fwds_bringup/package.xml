<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fwds_bringup</name>
  <version>0.1.0</version>
  <description>The fwds command: scenarios, orchestration, recording, replay and analysis.</description>
  <maintainer email="fwds@example.com">fwds maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>fwds_kinematics</exec_depend>
  <exec_depend>fwds_sim</exec_depend>
  <exec_depend>fwds_controller</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
