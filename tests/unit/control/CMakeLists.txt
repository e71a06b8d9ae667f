# Unit tests of control.
cr10_test(test_shaping SOURCES test_shaping.cpp LIBS control alloc_counter)
cr10_test(test_path_shaping SOURCES test_path_shaping.cpp LIBS control alloc_counter)
cr10_test(test_kinematics SOURCES test_kinematics.cpp LIBS control alloc_counter)
cr10_test(test_dynamics SOURCES test_dynamics.cpp LIBS control alloc_counter)
cr10_test(test_ik SOURCES test_ik.cpp LIBS control alloc_counter)
cr10_test(test_limits SOURCES test_limits.cpp LIBS control)
cr10_test(test_shaping_q16 SOURCES test_shaping_q16.cpp LIBS control_q16 control alloc_counter)
# The path shaper in Q16.16 against the double one; the executed beta by the project's estimator.
cr10_test(test_path_shaping_q16 SOURCES test_path_shaping_q16.cpp
          LIBS control_q16 control estimation alloc_counter)
# ... and libfixmath's own fix16_atan2, to show why the turning angle is not taken from it.
target_include_directories(test_path_shaping_q16 SYSTEM PRIVATE ${LIBFIXMATH_INCLUDE_DIR})
target_link_libraries(test_path_shaping_q16 PRIVATE ${LIBFIXMATH_LIBRARY})
# The offline estimators (a library of their own: the run summary and the analysis tools share it).
cr10_test(test_estimation SOURCES test_estimation.cpp LIBS estimation)
