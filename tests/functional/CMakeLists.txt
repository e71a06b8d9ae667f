# Functional tests: the whole core on the host HAL with a manual clock.
cr10_test(test_core
  SOURCES test_core.cpp
  LIBS firmware_app firmware_core firmware_config hal_host platform alloc_counter)
# Stop requests, the hold at the measured pose, re-arm rules, log errors, fault causes.
cr10_test(test_stop_rearm
  SOURCES test_stop_rearm.cpp
  LIBS firmware_app firmware_core firmware_config hal_host platform)
# Every fault cause provoked alone from motion: detection tick, controlled stop, re-arm; the
# workspace box in the running loop.
cr10_test(test_fault_causes
  SOURCES test_fault_causes.cpp
  LIBS firmware_core firmware_config hal_host platform)
# The same as processes: signals, --duration, log errors, cr10-sim on loopback.
cr10_test(test_stop_process SOURCES test_stop_process.cpp LIBS Threads::Threads)
add_dependencies(test_stop_process cr10-teleop cr10-sim)
target_compile_definitions(test_stop_process PRIVATE
  CR10_TELEOP_BIN="$<TARGET_FILE:cr10-teleop>" CR10_SIM_BIN="$<TARGET_FILE:cr10-sim>")
# The log's send stamps against cr10-sim's ServoJ arrivals on loopback (processes, ports
# 39860-39888); [.timing]: joystick event -> ServoJ received (docs/performance.md section 4).
cr10_test(test_send_stamps SOURCES test_send_stamps.cpp LIBS Threads::Threads)
add_dependencies(test_send_stamps cr10-teleop cr10-sim)
target_compile_definitions(test_send_stamps PRIVATE
  CR10_TELEOP_BIN="$<TARGET_FILE:cr10-teleop>" CR10_SIM_BIN="$<TARGET_FILE:cr10-sim>")
# Re-activation requested by the core and run on the link's activation thread (DobotTcpLink
# against the loopback controller simulator) while the tick keeps its period.
cr10_test(test_link_activation
  SOURCES test_link_activation.cpp
  LIBS firmware_app firmware_core firmware_config hal_host hal_linux platform Threads::Threads)
# The run summary against cr10-analyze's reading of the same log; flat memory over 10 h.
cr10_test(test_run_summary
  SOURCES test_run_summary.cpp
  LIBS firmware_app firmware_core firmware_config hal_host analysis platform)
# shaping.arithmetic q16 on the whole core: ShaperQ16 in the tick, the ten study patterns against
# float, the key and its errors, the study-pattern fixture of test_shaping_q16.
cr10_test(test_q16_core
  SOURCES test_q16_core.cpp
  LIBS firmware_app firmware_core firmware_config hal_host analysis platform)
add_dependencies(test_run_summary cr10-teleop)
target_compile_definitions(test_run_summary PRIVATE CR10_TELEOP_BIN="$<TARGET_FILE:cr10-teleop>")
# Mode path on the whole core: fidelity, lag bound, stops, idempotence ([.figures]: the table).
cr10_test(test_path_mode
  SOURCES test_path_mode.cpp
  LIBS firmware_app firmware_core firmware_config hal_host analysis platform)
cr10_test(test_preflight
  SOURCES test_preflight.cpp
  LIBS firmware_app)
# The core on CanopenLink and six simulated CiA 402 drives over a socketpair CAN transport.
cr10_test(test_canopen
  SOURCES test_canopen.cpp
  LIBS firmware_core firmware_config hal_linux hal_host hal_codec platform alloc_counter)

# End-to-end latency of the record (joystick sample receipt -> command sent) and its reporting.
cr10_test(test_latency
  SOURCES test_latency.cpp
  LIBS firmware_app firmware_core firmware_config hal_host platform)

# The no-allocation proof (docs/performance.md). The translation units of the tick (control,
# firmware_core), of the configuration and of the host HAL are compiled a second time here, with
# EIGEN_RUNTIME_NO_MALLOC, without NDEBUG and with a counting eigen_assert, whatever the build
# type (Release keeps its optimization, so 1e6 ticks take seconds). The objects come first on the
# link line, so the libraries' own copies are never pulled in, and every Eigen user in the binary
# sees the same definition of Eigen's inline allocation functions.
set(CR10_NOALLOC_TICKS_DEFAULT 1000000)
if(CR10_SANITIZE OR CMAKE_BUILD_TYPE STREQUAL "Debug")
  set(CR10_NOALLOC_TICKS_DEFAULT 20000)  # sanitizers slow the tick ~100x; 1e6 runs in Release
endif()
set(CR10_NOALLOC_TICKS ${CR10_NOALLOC_TICKS_DEFAULT} CACHE STRING
    "Ticks of the no-allocation proof (test_noalloc); env CR10_NOALLOC_TICKS overrides")
set(noalloc_sources "")
foreach(lib control firmware_core firmware_config hal_host)
  get_target_property(lib_sources ${lib} SOURCES)
  get_target_property(lib_dir ${lib} SOURCE_DIR)
  foreach(src ${lib_sources})
    if(NOT IS_ABSOLUTE ${src})
      set(src ${lib_dir}/${src})
    endif()
    list(APPEND noalloc_sources ${src})
  endforeach()
endforeach()
set(noalloc_flags -UNDEBUG -include ${CMAKE_CURRENT_SOURCE_DIR}/../support/eigen_malloc_check.hpp)
add_library(tick_noalloc_objects OBJECT ${noalloc_sources})
target_link_libraries(tick_noalloc_objects PRIVATE firmware_config firmware_core hal_host platform)
target_compile_definitions(tick_noalloc_objects PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(tick_noalloc_objects PRIVATE ${noalloc_flags})
cr10_set_warnings(tick_noalloc_objects)
cr10_test(test_noalloc
  SOURCES test_noalloc.cpp ../support/eigen_malloc_check.cpp
          $<TARGET_OBJECTS:tick_noalloc_objects>
  LIBS firmware_config firmware_core hal_host platform alloc_counter)
target_compile_definitions(test_noalloc PRIVATE EIGEN_RUNTIME_NO_MALLOC
                           CR10_NOALLOC_TICKS=${CR10_NOALLOC_TICKS})
target_compile_options(test_noalloc PRIVATE ${noalloc_flags})
# The no-allocation proof across the data path (docs/performance.md): core + real link + the CSV
# logger thread, counted on every thread; CanopenLink with the drives in a child process, and
# DobotTcpLink against cr10-sim as a process (ports 39550-39552).
if(CR10_SANITIZE OR CMAKE_BUILD_TYPE STREQUAL "Debug")
  set(CR10_NOALLOC_LINK_TICKS_DEFAULT 20000)
else()
  set(CR10_NOALLOC_LINK_TICKS_DEFAULT 100000)
endif()
cr10_test(test_noalloc_links
  SOURCES test_noalloc_links.cpp
  LIBS firmware_core firmware_config hal_linux hal_host hal_codec platform alloc_counter
       Threads::Threads)
add_dependencies(test_noalloc_links cr10-sim)
target_compile_definitions(test_noalloc_links PRIVATE CR10_SIM_BIN="$<TARGET_FILE:cr10-sim>"
                           CR10_NOALLOC_LINK_TICKS=${CR10_NOALLOC_LINK_TICKS_DEFAULT})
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
# The closed-loop simulated operator (operator:SHAPE) on the whole core (docs/operator-model.md).
cr10_test(test_tracking_operator_loop
  SOURCES test_tracking_operator_loop.cpp
  LIBS firmware_app firmware_core firmware_config hal_host analysis platform)
# The range property test (docs/numerics.md): every signal of control/signal_ranges.hpp on every
# tick of 1e6 adversarial ticks (fewer under sanitizers and Debug, as test_noalloc), and the check
# that the doc shows the code's tables. test_ranges_no_gain_clamp links a second copy of
# control/src/shaping.cpp compiled without the gain clamp (objects first on the link line, so the
# library's copy is never pulled in) and expects the same check to trip.
set(CR10_RANGES_TICKS_DEFAULT 1000000)
if(CR10_SANITIZE OR CMAKE_BUILD_TYPE STREQUAL "Debug")
  set(CR10_RANGES_TICKS_DEFAULT 20000)
endif()
set(CR10_RANGES_TICKS ${CR10_RANGES_TICKS_DEFAULT} CACHE STRING
    "Ticks of the range property test (test_ranges); env CR10_RANGES_TICKS overrides")
cr10_test(test_ranges
  SOURCES test_ranges.cpp
  LIBS firmware_app firmware_core firmware_config hal_host platform alloc_counter)
target_compile_definitions(test_ranges PRIVATE CR10_RANGES_TICKS=${CR10_RANGES_TICKS})
add_library(shaping_no_gain_clamp OBJECT ${PROJECT_SOURCE_DIR}/control/src/shaping.cpp)
target_link_libraries(shaping_no_gain_clamp PRIVATE control)
target_compile_definitions(shaping_no_gain_clamp PRIVATE CR10_TEST_NO_GAIN_CLAMP)
cr10_set_warnings(shaping_no_gain_clamp)
cr10_test(test_ranges_no_gain_clamp
  SOURCES test_ranges.cpp $<TARGET_OBJECTS:shaping_no_gain_clamp>
  LIBS firmware_app firmware_core firmware_config hal_host platform alloc_counter)
target_compile_definitions(test_ranges_no_gain_clamp PRIVATE CR10_TEST_NO_GAIN_CLAMP
                           CR10_RANGES_TICKS=${CR10_RANGES_TICKS})
# Soak (label soak, about 2 minutes of real time): cr10-teleop against cr10-sim --chaos on
# loopback ports 39510-39512, every tick of the log checked (tools/soak.sh, docs/soak.md).
add_test(NAME soak COMMAND ${PROJECT_SOURCE_DIR}/tools/soak.sh --duration 120 --seed 1 --rate 6
         --port 39510 --bin ${CMAKE_BINARY_DIR}/bin --out ${CMAKE_CURRENT_BINARY_DIR}/soak)
set_tests_properties(soak PROPERTIES LABELS soak TIMEOUT 300 RUN_SERIAL TRUE)
# Seeing a run: live telemetry (UDP JSON for PlotJuggler), the status line, cr10-plot (ports
# 39600-39649).
cr10_test(test_telemetry SOURCES test_telemetry.cpp LIBS firmware_app firmware_config)
add_dependencies(test_telemetry cr10-teleop cr10-plot)
target_compile_definitions(test_telemetry PRIVATE CR10_TELEOP_BIN="$<TARGET_FILE:cr10-teleop>"
                           CR10_PLOT_BIN="${CMAKE_BINARY_DIR}/bin/cr10-plot")
# The telemetry producer and sender thread allocate nothing after open (every thread counted).
cr10_test(test_telemetry_noalloc
  SOURCES test_telemetry_noalloc.cpp
  LIBS firmware_app firmware_config alloc_counter Threads::Threads)
