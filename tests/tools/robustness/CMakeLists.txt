# Short field-condition runs of the localiser on the simulator, scored by the
# bench-robustness scoring with generous but failable bounds.
agriloc_add_test(NAME robustness_test SOURCES robustness_test.cpp
  LIBS agriloc_bench agriloc_sim agriloc_localizer agriloc_config TIMEOUT 120)
# The published covariance: model rules and calibration (NEES / coverage).
agriloc_add_test(NAME covariance_calibration_test SOURCES coverage_test.cpp
  LIBS agriloc_bench agriloc_sim agriloc_localizer agriloc_config agriloc_io TIMEOUT 300)
