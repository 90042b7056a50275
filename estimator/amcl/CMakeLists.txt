# agriloc_amcl: KLD-adaptive Monte Carlo localisation No I/O, no threads.
add_library(agriloc_amcl STATIC
  src/amcl.cpp
  src/kld.cpp
  src/likelihood_field.cpp
  src/motion_model.cpp
  src/nav2_models.cpp
  src/rng.cpp)
target_include_directories(agriloc_amcl PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(agriloc_amcl PUBLIC agriloc_core PRIVATE agriloc_warnings)
# The sensor model's inner loop is the hot path: -O3 for this target only
# (no -march=native: the CI machine may differ; AGRILOC_NATIVE adds it globally).
target_compile_options(agriloc_amcl PRIVATE $<$<CONFIG:Release>:-O3>)
add_library(agriloc::amcl ALIAS agriloc_amcl)
agriloc_install_library(agriloc_amcl HEADERS include/agriloc/amcl)
