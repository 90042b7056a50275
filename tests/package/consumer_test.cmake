# ctest -R package_consumer: install the dev component of the build tree into a
# temporary prefix, then configure, build and run tests/package/consumer against it.
# -D BUILD_DIR=... -D SOURCE_DIR=... -D WORK_DIR=... [-D SANITIZE_FLAGS=<-fsanitize=...>]
file(REMOVE_RECURSE ${WORK_DIR})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message("${out}")
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix --component dev)
if(EXISTS ${WORK_DIR}/prefix/bin OR EXISTS ${WORK_DIR}/prefix/etc)
  message(FATAL_ERROR "the dev component installed more than headers, archives and the package")
endif()
string(REPLACE ";" " " SANITIZE_FLAGS "${SANITIZE_FLAGS}")
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/package/consumer -B ${WORK_DIR}/build
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_CXX_COMPILER_LAUNCHER=ccache
    "-DCMAKE_CXX_FLAGS=${SANITIZE_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${SANITIZE_FLAGS}")
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${WORK_DIR}/build/consumer)
