<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>xytable_hw_sim</name>
  <version>0.1.0</version>
  <description>Hardware emulation of the XY-table rig (the Appendix model of de Jager): encoder counts out, DA counts in, friction, torque ripple, quantization, sample clock, amplifier safety.</description>
  <maintainer email="dev@xytable.invalid">xytable developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>xytable_common</exec_depend>
  <exec_depend>xytable_msgs</exec_depend>
  <exec_depend>xytable_contract</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
