<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>xytable_contract</name>
  <version>0.1.0</version>
  <description>The xytable hardware contract without ROS: topic names, status codes, the sample-rate range, and the wire protocol between a driver and an amplifier/encoder board. Pure Python; the QoS profiles live beside it in xytable_common.qos.</description>
  <maintainer email="dev@xytable.invalid">xytable developers</maintainer>
  <license>Apache-2.0</license>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
