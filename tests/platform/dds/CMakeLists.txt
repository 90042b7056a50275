# platform/dds tests. Every test uses its own DDS domain id (17..) and a namespace with the
# process id, and Cyclone is pinned to loopback by CTest (CYCLONEDDS_URI).
agriloc_add_test(NAME dds_publisher_test SOURCES dds_publisher_test.cpp
  LIBS agriloc_dds TIMEOUT 120 LABELS dds)
agriloc_add_test(NAME dds_wire_test SOURCES dds_wire_test.cpp LIBS agriloc_dds LABELS dds)
agriloc_add_test(NAME dds_initial_pose_test SOURCES dds_initial_pose_test.cpp LIBS agriloc_dds LABELS dds)
