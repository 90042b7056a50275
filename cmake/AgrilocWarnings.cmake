# agriloc_warnings: the warning set every agriloc target links privately.
add_library(agriloc_warnings INTERFACE)
target_compile_options(agriloc_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wconversion -Wshadow -Wnon-virtual-dtor>
  $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra>)
if(AGRILOC_WERROR)
  target_compile_options(agriloc_warnings INTERFACE -Werror)
endif()
if(AGRILOC_NATIVE)
  target_compile_options(agriloc_warnings INTERFACE -march=native)
endif()
