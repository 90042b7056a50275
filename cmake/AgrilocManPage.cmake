# Generate a gzipped man page from a program's --help (run with cmake -P).
#
#   cmake -DBIN=path/to/agriloc -DNAME=agriloc -DSECTION=1 -DSUMMARY="..." -DVERSION=0.1.0
#         -DSUBCOMMANDS=ON -DOUT=agriloc.1.gz -P AgrilocManPage.cmake
#
# The page is the --help text verbatim (no-fill), plus, with SUBCOMMANDS, one
# section per command listed under "commands:" with that command's --help.
# roff specials are escaped; gzip -9n keeps the output byte-reproducible.

foreach(v BIN NAME SECTION SUMMARY VERSION OUT)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "AgrilocManPage: ${v} not set")
  endif()
endforeach()

function(_help out_var)
  execute_process(COMMAND ${BIN} ${ARGN} --help OUTPUT_VARIABLE o ERROR_VARIABLE e RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "AgrilocManPage: '${BIN} ${ARGN} --help' failed (${rc}): ${e}")
  endif()
  set(${out_var} "${o}" PARENT_SCOPE)
endfunction()

function(_roff text out_var)
  string(REPLACE "\\" "\\e" text "${text}")
  string(REGEX REPLACE "(^|\n)([.'])" "\\1\\\\&\\2" text "${text}")
  string(REPLACE "\n-" "\n\\-" text "${text}")
  set(${out_var} "${text}" PARENT_SCOPE)
endfunction()

_help(main)
_roff("${main}" main_roff)
string(TOUPPER "${NAME}" upper)
set(page ".TH ${upper} ${SECTION} \"\" \"${NAME} ${VERSION}\" \"agriloc\"\n")
string(APPEND page ".SH NAME\n${NAME} \\- ${SUMMARY}\n")
string(APPEND page ".SH SYNOPSIS\n.nf\n${main_roff}.fi\n")

if(SUBCOMMANDS)
  string(REGEX MATCH "commands:\n(( +[a-z][a-z-]*  [^\n]*\n)+)" block "${main}")
  string(REGEX MATCHALL "\n +[a-z][a-z-]*  " names "\n${CMAKE_MATCH_1}")
  string(APPEND page ".SH COMMANDS\n")
  foreach(n IN LISTS names)
    string(STRIP "${n}" n)
    _help(sub ${n})
    _roff("${sub}" sub_roff)
    string(APPEND page ".SS ${n}\n.nf\n${sub_roff}.fi\n")
  endforeach()
endif()

string(APPEND page ".SH FILES\n.TP\n/etc/agriloc/agriloc.yaml\nconfiguration\n.TP\n/etc/agriloc/cyclonedds.xml\n"
                   "Cyclone DDS profile of the service (loopback only as installed)\n")
string(APPEND page ".SH SEE ALSO\n")
if(NAME STREQUAL "agrilocd")
  string(APPEND page ".BR agriloc (1),\n.BR systemctl (1)\n")
else()
  string(APPEND page ".BR agrilocd (8)\n")
endif()

get_filename_component(dir "${OUT}" DIRECTORY)
file(MAKE_DIRECTORY "${dir}")
string(REGEX REPLACE "\\.gz$" "" plain "${OUT}")
file(WRITE "${plain}" "${page}")
execute_process(COMMAND gzip -9nf "${plain}" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "AgrilocManPage: gzip failed for ${plain}")
endif()
