# Tests of agriloc_mapstore: compiled maps, the tile pool, the tiled fields; the .agrimap fuzzer.
agriloc_add_test(NAME mapstore_test SOURCES mapstore_test.cpp LIBS agriloc_mapstore agriloc_ndt TIMEOUT 120)
agriloc_add_test(NAME mapstore_alloc_test SOURCES mapstore_alloc_test.cpp
  LIBS agriloc_mapstore agriloc_test_alloc TIMEOUT 60)
agriloc_add_fuzzer(NAME mapstore_fuzz_agrimap SOURCES fuzz_agrimap.cpp LIBS agriloc_mapstore
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
