<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>xytable_hw_replay</name>
  <version>0.1.0</version>
  <description>A hardware kind that replays a recorded bag's table/encoder stream open loop, behind the emulator's hardware contract (sample clocks, run protocol, commander, diagnostics): the third kind of xytable_bringup.hardware_kinds, and the worked example of adding one.</description>
  <maintainer email="dev@xytable.invalid">xytable developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>xytable_contract</exec_depend>
  <exec_depend>xytable_hw_sim</exec_depend>
  <exec_depend>xytable_analysis</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
