# Short field-condition runs of the localiser on the simulator, scored by the
# bench-robustness scoring with generous but failable bounds.
agriloc_add_test(NAME robustness_test SOURCES robustness_test.cpp
  LIBS agriloc_bench agriloc_sim agriloc_localizer agriloc_config TIMEOUT 120)
