# agriloc_bench: the scoring of the field-robustness runs, shared by
# `agriloc bench-robustness` and the robustness tests.
add_library(agriloc_bench STATIC src/robustness.cpp src/coverage.cpp)
target_include_directories(agriloc_bench PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_bench PUBLIC agriloc_sim agriloc_localizer agriloc_config PRIVATE agriloc_warnings)
