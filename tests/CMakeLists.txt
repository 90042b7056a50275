# tests/ mirrors the source folders.
add_subdirectory(support)
agriloc_add_subdirs(estimator drivers platform tools)
add_subdirectory(package)
