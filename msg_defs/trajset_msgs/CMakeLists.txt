cmake_minimum_required(VERSION 3.16)
project(trajset_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AnchorSet.msg"
  "msg/AnchorSelection.msg"
  "msg/ServedSet.msg"
  "msg/ServedSets.msg"
  "srv/GetAnchorSet.srv"
  "srv/GetAnchorSelection.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs nav_msgs
)

# The PyPI ros-jazzy-* wheels export their *__rosidl_generator_py targets with the include
# folders of the container they were built in (/opt/python/cp311-cp311/include/python3.11 and
# its NumPy); point every such imported target at this machine's Python and NumPy instead.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_tgt IN LISTS _imported)
  if(_tgt MATCHES "__rosidl_generator_py$")
    set_target_properties(${_tgt} PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
