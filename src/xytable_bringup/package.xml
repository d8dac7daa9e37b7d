<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>xytable_bringup</name>
  <version>0.1.0</version>
  <description>The xytable project command: scenarios, parameter files, running the node graph, reproduce and bench.</description>
  <maintainer email="dev@xytable.invalid">xytable developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>xytable_contract</exec_depend>
  <exec_depend>xytable_hw_sim</exec_depend>
  <exec_depend>xytable_control</exec_depend>
  <exec_depend>xytable_bag</exec_depend>
  <exec_depend>xytable_driver</exec_depend>
  <exec_depend>xytable_analysis</exec_depend>
  <exec_depend>xytable_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>xytable_common</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
