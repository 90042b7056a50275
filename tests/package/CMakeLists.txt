# The installed CMake package: a project outside the tree finds and links it. In a
# sanitizer build the installed archives are instrumented, so the consumer is built
# with the same -fsanitize flags (AgrilocSanitize.cmake).
add_test(NAME package_consumer
  COMMAND ${CMAKE_COMMAND} -D BUILD_DIR=${PROJECT_BINARY_DIR} -D SOURCE_DIR=${PROJECT_SOURCE_DIR}
          -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
          "-D SANITIZE_FLAGS=${_agriloc_san_link}" -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
set_tests_properties(package_consumer PROPERTIES TIMEOUT 600 PASS_REGULAR_EXPRESSION "consumer: estimate")
