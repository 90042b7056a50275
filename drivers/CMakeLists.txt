# drivers/: bytes in, timestamped estimator structs out.
agriloc_add_subdirs(scip can)
