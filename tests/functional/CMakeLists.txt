# Functional tests: the whole core on the host HAL with a manual clock.
cr10_test(test_core
  SOURCES test_core.cpp
  LIBS firmware_app firmware_core firmware_config hal_host platform alloc_counter)
cr10_test(test_preflight
  SOURCES test_preflight.cpp
  LIBS firmware_app)
# The core on CanopenLink and six simulated CiA 402 drives over a socketpair CAN transport.
cr10_test(test_canopen
  SOURCES test_canopen.cpp
  LIBS firmware_core firmware_config hal_linux hal_host hal_codec platform alloc_counter)
# SocketCAN on a vcan interface ([vcan], hidden from discovery): its own CTest entry reports
# skipped where kernel CAN or the interface is missing.
cr10_test(test_canopen_vcan
  SOURCES test_canopen_vcan.cpp
  LIBS firmware_config hal_linux hal_host hal_codec)
add_test(NAME test_canopen_vcan:vcan COMMAND test_canopen_vcan "[vcan]")
set_tests_properties(test_canopen_vcan:vcan PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
# The experiment tools (record, replay, analyze, study) run as processes.
cr10_test(test_study_tools SOURCES test_study_tools.cpp LIBS analysis hal_host)
add_dependencies(test_study_tools cr10-record cr10-replay cr10-analyze cr10-study)
target_compile_definitions(test_study_tools PRIVATE
  CR10_RECORD_BIN="$<TARGET_FILE:cr10-record>" CR10_REPLAY_BIN="$<TARGET_FILE:cr10-replay>"
  CR10_ANALYZE_BIN="$<TARGET_FILE:cr10-analyze>" CR10_STUDY_BIN="$<TARGET_FILE:cr10-study>")
