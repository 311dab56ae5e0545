<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fwds_kinematics</name>
  <version>0.1.0</version>
  <description>Kinematics library for front-wheel-drive-and-steer (FWDS) car formations: models, chained form, controllers, references, batch simulation (numpy, and compiled with numba).</description>
  <maintainer email="fwds@example.com">fwds maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-daqp-pip</exec_depend>
  <exec_depend>python3-casadi-pip</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
