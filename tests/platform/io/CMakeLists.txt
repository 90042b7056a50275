# Tests of agriloc_io: TUM, maps, CARMEN; fuzzers; bench_io.
agriloc_add_test(NAME io_tum_test SOURCES tum_test.cpp LIBS agriloc_io TIMEOUT 60)
agriloc_add_test(NAME io_map_loader_test SOURCES map_loader_test.cpp LIBS agriloc_io TIMEOUT 60)
agriloc_add_test(NAME io_carmen_test SOURCES carmen_test.cpp LIBS agriloc_io TIMEOUT 60)

set(_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
foreach(_f IN ITEMS map:1 carmen:2 tum:3)
  string(REPLACE ":" ";" _p ${_f})
  list(GET _p 0 _name)
  list(GET _p 1 _id)
  agriloc_add_fuzzer(NAME io_fuzz_${_name} SOURCES fuzz_io.cpp LIBS agriloc_io CORPUS ${_corpus}/${_name})
  target_compile_definitions(io_fuzz_${_name} PRIVATE AGRILOC_FUZZ_TARGET=${_id})
endforeach()

if(AGRILOC_BUILD_BENCHMARKS)
  add_executable(bench_io bench_io.cpp)
  target_link_libraries(bench_io PRIVATE agriloc_io benchmark::benchmark agriloc_warnings)
  target_compile_definitions(bench_io PRIVATE AGRILOC_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
endif()

# Separate binary: agriloc_test_alloc replaces the global operator new.
agriloc_add_test(NAME io_carmen_alloc_test SOURCES carmen_alloc_test.cpp LIBS agriloc_io agriloc_test_alloc TIMEOUT 60)
