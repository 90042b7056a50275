# agriloc_bag: rosbag2 recordings (MCAP and sqlite3 storage) and the CDR
# decoders of the ROS 2 messages agriloc consumes. Offline/start-up code: errors
# are BagError exceptions naming the file; the record parser and the CDR
# decoders are pure functions over byte spans (fuzzed in tests/platform/bag).
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)

add_library(agriloc_bag STATIC
  src/bag_reader.cpp
  src/cdr.cpp
  src/mcap.cpp
  src/replay_source.cpp
  src/sqlite_storage.cpp)
target_include_directories(agriloc_bag PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_bag
  PUBLIC agriloc_core
  PRIVATE PkgConfig::LZ4 PkgConfig::ZSTD PkgConfig::SQLITE3 yaml-cpp agriloc_warnings)
