# estimator/: pure algorithms. No I/O, no threads, no clocks.
add_subdirectory(core)
add_subdirectory(amcl)
add_subdirectory(global)
add_subdirectory(ndt)
add_subdirectory(localizer)

# agriloc::estimator: the whole estimator (the Localizer and every part of it).
add_library(agriloc_estimator INTERFACE)
target_link_libraries(agriloc_estimator INTERFACE agriloc_localizer agriloc_amcl agriloc_ndt agriloc_global agriloc_core)
add_library(agriloc::estimator ALIAS agriloc_estimator)
agriloc_install_library(agriloc_estimator)
