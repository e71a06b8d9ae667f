# Unit tests of analysis.
cr10_test(test_analysis SOURCES test_beta.cpp test_csv.cpp test_operator_metrics.cpp LIBS analysis)
# The shaping law judged on the executed path (control + the beta estimator).
cr10_test(test_shaping_beta SOURCES test_shaping_beta.cpp LIBS control analysis)
# cr10-shape command line, run as a process.
cr10_test(test_cr10_shape_cli SOURCES test_cr10_shape_cli.cpp LIBS analysis)
add_dependencies(test_cr10_shape_cli cr10-shape)
target_compile_definitions(test_cr10_shape_cli PRIVATE CR10_SHAPE_BIN="$<TARGET_FILE:cr10-shape>")
# Run metrics, study tables and the tracing-to-session conversion.
cr10_test(test_analysis_metrics SOURCES test_metrics.cpp LIBS analysis)
# The fast path fidelity and the one-pass run-log reader against their brute-force oracles, and
# the cancel checks of the long analyses.
cr10_test(test_analysis_scale
  SOURCES test_path_fidelity_index.cpp test_run_log_stream.cpp
  LIBS analysis)
