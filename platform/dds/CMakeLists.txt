# agriloc_dds: ROS 2 topics over Cyclone DDS (C API), no ROS dependency.
# The message types are generated from idl/*.idl by idlc at build time.
find_program(AGRILOC_IDLC idlc REQUIRED)

set(_gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(_idl ${CMAKE_CURRENT_SOURCE_DIR}/idl)
file(MAKE_DIRECTORY ${_gen})
foreach(_name ros2_types agriloc_msgs ros2_node)
  add_custom_command(
    OUTPUT ${_gen}/${_name}.c ${_gen}/${_name}.h
    COMMAND ${AGRILOC_IDLC} -l c -x final -I ${_idl} -o ${_gen} ${_idl}/${_name}.idl
    DEPENDS ${_idl}/${_name}.idl ${_idl}/ros2_types.idl
    COMMENT "idlc ${_name}.idl"
    VERBATIM)
endforeach()

add_library(agriloc_dds STATIC
  src/wire.cpp
  src/initial_pose.cpp
  src/publisher.cpp
  src/publisher_services.cpp
  src/ros_node.cpp
  src/inputs.cpp
  src/input_readers.cpp
  src/echo.cpp
  ${_gen}/ros2_types.c
  ${_gen}/agriloc_msgs.c
  ${_gen}/ros2_node.c)
target_include_directories(agriloc_dds PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
# Generated headers: SYSTEM, so the project's C++ warning set does not apply to idlc output.
target_include_directories(agriloc_dds SYSTEM PUBLIC $<BUILD_INTERFACE:${_gen}>)
target_link_libraries(agriloc_dds
  PUBLIC agriloc_core agriloc_bag CycloneDDS::ddsc tl::expected
  PRIVATE agriloc_warnings)
