agriloc_add_subdirs(core amcl ndt localizer scip can config io mapstore bag runtime dds daemon sim eval agriloc)
