# platform/: configuration, files, threads, clocks, queues, watchdog, logging, DDS, the daemon.
agriloc_add_subdirs(config io bag runtime dds daemon)
