cmake_minimum_required(VERSION 3.8)
project(xytable_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/EncoderSample.msg"
  "msg/AmplifierSetpoint.msg"
  "msg/ReferenceSample.msg"
  "msg/ReferenceChunk.msg"
  "msg/ControllerState.msg"
  "msg/PlantTruth.msg"
  "msg/ParameterChange.msg"
  "srv/Step.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
