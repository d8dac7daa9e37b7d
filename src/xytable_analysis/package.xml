<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>xytable_analysis</name>
  <version>0.1.0</version>
  <description>Offline analysis of xytable bags: per-cycle tracking error, parameter convergence, effort, timing; PNG figures in the manner of the paper.</description>
  <maintainer email="dev@xytable.invalid">xytable developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>xytable_contract</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
