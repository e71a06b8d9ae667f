# Tests of the command-line tools (run the built binaries).
cr10_test(test_cr10_kin SOURCES test_cr10_kin.cpp LIBS control)
add_dependencies(test_cr10_kin cr10-kin)
target_compile_definitions(test_cr10_kin PRIVATE CR10_KIN_BIN="$<TARGET_FILE:cr10-kin>")

# cr10-jitter statistics: percentiles, histogram, cyclictest parser, pass/fail.
cr10_test(test_jitter_stats SOURCES test_jitter_stats.cpp LIBS jitter_stats)
# cr10-analyze and cr10-replay interrupted by SIGINT/SIGTERM: exit code 130, prompt stop.
cr10_test(test_analysis_interrupt SOURCES test_analysis_interrupt.cpp)
add_dependencies(test_analysis_interrupt cr10-analyze cr10-replay)
target_compile_definitions(test_analysis_interrupt PRIVATE
  CR10_ANALYZE_BIN="$<TARGET_FILE:cr10-analyze>" CR10_REPLAY_BIN="$<TARGET_FILE:cr10-replay>")
