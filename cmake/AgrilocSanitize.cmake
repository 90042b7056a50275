# Sanitizer and fuzzing builds (included before any target is defined, so the
# flags reach every library, tool and test of the build).
#
#   AGRILOC_SANITIZE=address   ASan + UBSan, UBSan fatal (-fno-sanitize-recover=all)
#   AGRILOC_SANITIZE=thread    TSan; reports fail the test (halt_on_error, see tools/test.sh)
#   AGRILOC_FUZZ=ON            clang only: every library is built with
#                              -fsanitize=fuzzer-no-link,address,undefined (coverage
#                              feedback and ASan inside the parsers), fuzz targets link
#                              libFuzzer (agriloc_add_fuzzer), UBSan fatal.
#
# Each uses its own build folder (tools/test.sh --sanitize uses build-asan/ and
# build-tsan/). Runtime options for the test run are in tools/test.sh; TSan
# suppressions (third-party code only) in tests/tsan.supp.
set(AGRILOC_SANITIZE "" CACHE STRING "Sanitizer build: address (ASan + UBSan) or thread (TSan); empty: none")
set_property(CACHE AGRILOC_SANITIZE PROPERTY STRINGS "" address thread)

set(_agriloc_san_compile "")
set(_agriloc_san_link "")
if(AGRILOC_SANITIZE STREQUAL "address")
  set(_agriloc_san_compile -fsanitize=address,undefined -fno-sanitize-recover=all)
  set(_agriloc_san_link -fsanitize=address,undefined)
elseif(AGRILOC_SANITIZE STREQUAL "thread")
  set(_agriloc_san_compile -fsanitize=thread)
  set(_agriloc_san_link -fsanitize=thread)
elseif(NOT AGRILOC_SANITIZE STREQUAL "")
  message(FATAL_ERROR "AGRILOC_SANITIZE='${AGRILOC_SANITIZE}': allowed values are address, thread or empty")
endif()

if(AGRILOC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AGRILOC_FUZZ=ON needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ "
                        "-DCMAKE_C_COMPILER=clang (Debian: clang libclang-rt-14-dev)")
  endif()
  if(NOT AGRILOC_SANITIZE STREQUAL "")
    message(FATAL_ERROR "AGRILOC_FUZZ=ON already builds with ASan + UBSan: leave AGRILOC_SANITIZE empty")
  endif()
  set(_agriloc_san_compile -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all)
  set(_agriloc_san_link -fsanitize=address,undefined)
endif()

if(_agriloc_san_compile)
  # Readable reports: frame pointers and line tables.
  add_compile_options(${_agriloc_san_compile} -fno-omit-frame-pointer -g)
  add_link_options(${_agriloc_san_link})
  # How much slower tests run: agriloc_add_test scales its CTest timeouts.
  if(AGRILOC_SANITIZE STREQUAL "thread")
    set(AGRILOC_TIMEOUT_FACTOR 6)
  else()
    set(AGRILOC_TIMEOUT_FACTOR 3)
  endif()
else()
  set(AGRILOC_TIMEOUT_FACTOR 1)
endif()
