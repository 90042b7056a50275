agriloc_add_subdirs(core amcl ndt localizer scip can config io runtime dds daemon sim eval agriloc robustness)
