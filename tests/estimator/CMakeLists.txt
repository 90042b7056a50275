agriloc_add_subdirs(core amcl global ndt localizer scip can config io runtime dds daemon sim eval agriloc)
