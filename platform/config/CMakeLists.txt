# agriloc_config: the YAML configuration loader over every component's params.
# The components' parameter headers are used header-only (their libraries may
# not exist in every build), so their include folders are added directly.
add_library(agriloc_config STATIC
  src/config.cpp
  src/config_dump.cpp
  src/config_load.cpp
  src/config_nav2.cpp
  src/config_suggest.cpp
  src/config_validate.cpp)
target_include_directories(agriloc_config PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/estimator/amcl/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/estimator/ndt/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/estimator/global/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/estimator/localizer/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/drivers/scip/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/drivers/can/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/platform/runtime/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/platform/dds/include>)
target_link_libraries(agriloc_config PUBLIC agriloc_core agriloc_io PRIVATE yaml-cpp agriloc_warnings)
