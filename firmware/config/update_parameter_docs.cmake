# Rewrites the generated part of docs/configuration.md (between its markers) with the output of
# `cr10-teleop --print-parameters`. The test test_parameters fails until this is run after a
# change to the parameter tables (firmware/config/src/parameters.cpp).
#
#   cmake -DTELEOP=build/bin/cr10-teleop -P firmware/config/update_parameter_docs.cmake
if(NOT TELEOP)
  message(FATAL_ERROR "give -DTELEOP=<path to cr10-teleop>")
endif()
get_filename_component(root "${CMAKE_CURRENT_LIST_DIR}/../.." ABSOLUTE)
set(doc "${root}/docs/configuration.md")
execute_process(COMMAND "${TELEOP}" --print-parameters OUTPUT_VARIABLE generated
                RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "${TELEOP} --print-parameters failed (${status})")
endif()
file(READ "${doc}" text)
string(FIND "${text}" "<!-- parameters: generated" begin)
string(FIND "${text}" "<!-- parameters: end -->" end)
if(begin EQUAL -1 OR end EQUAL -1)
  message(FATAL_ERROR "${doc}: the parameter markers are missing")
endif()
string(LENGTH "<!-- parameters: end -->\n" end_length)
math(EXPR after "${end} + ${end_length}")
string(SUBSTRING "${text}" 0 ${begin} head)
string(SUBSTRING "${text}" ${after} -1 tail)
file(WRITE "${doc}" "${head}${generated}${tail}")
message(STATUS "updated ${doc}")
