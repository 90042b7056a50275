# drivers/: bytes in, timestamped estimator structs out.
add_subdirectory(scip)
add_subdirectory(can)

# agriloc::drivers: the Hokuyo and the Husky CAN drivers.
add_library(agriloc_drivers INTERFACE)
target_link_libraries(agriloc_drivers INTERFACE agriloc_scip agriloc_can)
add_library(agriloc::drivers ALIAS agriloc_drivers)
agriloc_install_library(agriloc_drivers)
