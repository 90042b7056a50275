# Test support: allocation counting (links a replacement global operator new).
add_library(agriloc_test_alloc STATIC alloc_counter.cpp)
target_include_directories(agriloc_test_alloc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(agriloc_test_alloc PRIVATE agriloc_warnings)

agriloc_add_test(NAME support_alloc_counter_test SOURCES alloc_counter_test.cpp
  LIBS agriloc_test_alloc)

# Benchmarks that open Cyclone DDS: dds_loopback.hpp pins them to loopback.
add_library(agriloc_dds_loopback INTERFACE)
target_include_directories(agriloc_dds_loopback INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(agriloc_dds_loopback INTERFACE
  AGRILOC_LOOPBACK_DDS_URI="file://${PROJECT_SOURCE_DIR}/config/cyclonedds-lo.xml")
