# Short field-condition runs of the localiser on the simulator (issue 9):
# the bench-robustness criteria with generous but failable bounds.
if(NOT TARGET agriloc_sim OR NOT TARGET agriloc_localizer OR NOT TARGET agriloc_config)
  return()
endif()
agriloc_add_test(NAME robustness_test SOURCES robustness_test.cpp
  LIBS agriloc_sim agriloc_localizer agriloc_config TIMEOUT 120)
