# Tests of agriloc_bag: MCAP (hand-built, all compressions, CRCs, truncation),
# CDR decoders, BagReader/BagReplaySource on the MIT bags and hand-built bags,
# replay --bag end to end; fuzzers for the MCAP records and the CDR decoders.
pkg_check_modules(BAG_TEST_DEPS REQUIRED IMPORTED_TARGET liblz4 libzstd sqlite3)

agriloc_add_test(NAME bag_mcap_test SOURCES mcap_test.cpp LIBS agriloc_bag PkgConfig::BAG_TEST_DEPS TIMEOUT 60)
agriloc_add_test(NAME bag_cdr_test SOURCES cdr_test.cpp LIBS agriloc_bag PkgConfig::BAG_TEST_DEPS TIMEOUT 60)
agriloc_add_test(NAME bag_reader_test SOURCES bag_reader_test.cpp LIBS agriloc_bag PkgConfig::BAG_TEST_DEPS TIMEOUT 120)
target_compile_definitions(bag_reader_test PRIVATE AGRILOC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/bag_reader")

agriloc_add_test(NAME bag_replay_e2e_test SOURCES replay_bag_e2e_test.cpp LIBS agriloc_bag TIMEOUT 300)
  target_compile_definitions(bag_replay_e2e_test PRIVATE
    AGRILOC_BIN="$<TARGET_FILE:agriloc>"
    AGRILOC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/replay_bag")
add_dependencies(bag_replay_e2e_test agriloc)

set(_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
foreach(_f IN ITEMS mcap:1 cdr:2)
  string(REPLACE ":" ";" _p ${_f})
  list(GET _p 0 _name)
  list(GET _p 1 _id)
  agriloc_add_fuzzer(NAME bag_fuzz_${_name} SOURCES fuzz_bag.cpp LIBS agriloc_bag CORPUS ${_corpus}/${_name})
  target_compile_definitions(bag_fuzz_${_name} PRIVATE AGRILOC_FUZZ_TARGET=${_id})
endforeach()
