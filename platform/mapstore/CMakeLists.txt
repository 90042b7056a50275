# agriloc_mapstore: compiled, tiled maps (.agrimap): compiler, reader, fixed tile pool, tiled fields.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
add_library(agriloc_mapstore STATIC
  src/agrimap_format.cpp
  src/agrimap_file.cpp
  src/map_compiler.cpp
  src/map_source.cpp
  src/tile_store.cpp
  src/tiled_field.cpp)
target_include_directories(agriloc_mapstore PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(agriloc_mapstore PUBLIC agriloc_core agriloc_amcl agriloc_io tl::expected
  PRIVATE PkgConfig::ZSTD agriloc_warnings)
