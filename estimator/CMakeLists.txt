# estimator/: pure algorithms. No I/O, no threads, no clocks.
agriloc_add_subdirs(core amcl global ndt localizer)
