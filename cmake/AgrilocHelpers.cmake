# Small helpers shared by the module CMakeLists files.

# Where the workplace's shared/ folder (real logs, maps) is: beside the clone by
# default; tests that need its data skip with a message when it is absent.
if(NOT DEFINED AGRILOC_SHARED_DIR)
  set(_agriloc_shared "${PROJECT_SOURCE_DIR}/../shared")
  if(NOT EXISTS "${_agriloc_shared}/data" AND EXISTS "/work/shared/data")
    set(_agriloc_shared "/work/shared")
  endif()
  get_filename_component(_agriloc_shared "${_agriloc_shared}" ABSOLUTE)
  set(AGRILOC_SHARED_DIR "${_agriloc_shared}" CACHE PATH "shared/ folder with the real data sets")
endif()

# agriloc_add_subdirs(<dir>...): add each sub-folder that has a CMakeLists.txt, so
# modules can be added without editing the parent.
function(agriloc_add_subdirs)
  foreach(d IN LISTS ARGN)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
      add_subdirectory(${d})
    endif()
  endforeach()
endfunction()

# agriloc_add_test(NAME <name> SOURCES <src>... LIBS <lib>... [LABELS <l>...] [TIMEOUT <s>])
# One GoogleTest executable registered with CTest. Links gtest_main unless
# NO_GTEST_MAIN is given.
function(agriloc_add_test)
  cmake_parse_arguments(T "NO_GTEST_MAIN" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest agriloc_warnings)
  target_include_directories(${T_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)  # temp_dir.hpp, ...
  if(NOT T_NO_GTEST_MAIN)
    target_link_libraries(${T_NAME} PRIVATE GTest::gtest_main)
  endif()
  target_compile_definitions(${T_NAME} PRIVATE
    AGRILOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AGRILOC_SHARED_DIR="${AGRILOC_SHARED_DIR}")
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  math(EXPR T_TIMEOUT "${T_TIMEOUT} * ${AGRILOC_TIMEOUT_FACTOR}")
  set_tests_properties(${T_NAME} PROPERTIES TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/config/cyclonedds-lo.xml")
  if(T_LABELS)
    set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}")
  endif()
endfunction()

# agriloc_add_fuzzer(NAME <name> SOURCES <src>... LIBS <lib>... [CORPUS <dir>])
# A fuzz target defining LLVMFuzzerTestOneInput. With AGRILOC_FUZZ=ON (clang) it is
# a libFuzzer binary (the libraries it links are instrumented too, see
# AgrilocSanitize.cmake; tools/fuzz.sh runs them); otherwise it links tests/support/fuzz_driver.cpp, which
# replays the corpus plus a fixed-seed stream of random and mutated inputs, and
# is registered with CTest so every parser is fuzzed on every test run (with
# ASan + UBSan in the address build).
function(agriloc_add_fuzzer)
  cmake_parse_arguments(F "" "NAME;CORPUS" "SOURCES;LIBS" ${ARGN})
  if(AGRILOC_FUZZ)
    add_executable(${F_NAME} ${F_SOURCES})
    target_compile_options(${F_NAME} PRIVATE -fsanitize=fuzzer)
    target_link_options(${F_NAME} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${F_NAME} ${F_SOURCES} ${PROJECT_SOURCE_DIR}/tests/support/fuzz_driver.cpp)
    set(args --runs 20000)
    if(F_CORPUS)
      list(APPEND args ${F_CORPUS})
    endif()
    add_test(NAME ${F_NAME} COMMAND ${F_NAME} ${args})
    math(EXPR _timeout "300 * ${AGRILOC_TIMEOUT_FACTOR}")
    set_tests_properties(${F_NAME} PROPERTIES TIMEOUT ${_timeout} LABELS fuzz)
  endif()
  target_link_libraries(${F_NAME} PRIVATE ${F_LIBS} agriloc_warnings)
endfunction()
