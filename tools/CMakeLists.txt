# Analysis library and tools. Tools may use firmware_core, hal_host, platform, control; never a main.
add_library(analysis STATIC
  analysis/src/csv.cpp
  analysis/src/metrics.cpp
  analysis/src/motion_set.cpp
  analysis/src/operator_metrics.cpp
  analysis/src/polyline_distance.cpp
  analysis/src/reference_inputs.cpp
  analysis/src/report.cpp
  analysis/src/run_log.cpp
  analysis/src/tracing_session.cpp
)
target_include_directories(analysis PUBLIC analysis/include)
target_link_libraries(analysis PUBLIC control estimation Eigen3::Eigen)  # control: the shaping mode list
cr10_set_warnings(analysis)

# cr10_tool(<name> SOURCES ... LIBS ...): a command-line tool landing in build/bin/<name>.
function(cr10_tool name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS})
  target_compile_definitions(${name} PRIVATE CR10_SOURCE_DIR="${CR10_SOURCE_DIR}")
  cr10_set_warnings(${name})
endfunction()

cr10_tool(cr10-shape SOURCES cr10_shape/main.cpp LIBS control analysis CLI11::CLI11)
cr10_tool(cr10-kin SOURCES cr10_kin/main.cpp LIBS control firmware_config hal_codec CLI11::CLI11)
cr10_tool(cr10-joy SOURCES cr10_joy/main.cpp LIBS hal_linux hal_host hal_codec firmware_config CLI11::CLI11)
cr10_tool(cr10-sim SOURCES cr10_sim/main.cpp LIBS hal_host platform CLI11::CLI11)
# cr10-soak: the operator session and the per-tick checker of tools/soak.sh (docs/soak.md).
cr10_tool(cr10-soak SOURCES cr10_soak/main.cpp LIBS analysis firmware_config hal_host CLI11::CLI11)

# cr10-jitter: wake-up latency of PeriodicTimer (and the whole core) vs cyclictest.
add_library(jitter_stats STATIC cr10_jitter/jitter_stats.cpp)
target_include_directories(jitter_stats PUBLIC cr10_jitter)
target_link_libraries(jitter_stats PRIVATE hal_codec)  # hal_codec/text.hpp
cr10_set_warnings(jitter_stats)
cr10_tool(cr10-jitter SOURCES cr10_jitter/main.cpp
          LIBS jitter_stats firmware_app firmware_core firmware_config platform CLI11::CLI11
               Threads::Threads)

# The experiment tools: record sessions, replay them, analyze run logs, run the study.
cr10_tool(cr10-record SOURCES cr10_record/main.cpp LIBS firmware_app firmware_config platform analysis CLI11::CLI11)
cr10_tool(cr10-replay SOURCES cr10_replay/main.cpp LIBS firmware_app firmware_config analysis CLI11::CLI11)
cr10_tool(cr10-analyze SOURCES cr10_analyze/main.cpp LIBS analysis CLI11::CLI11)
cr10_tool(cr10-study SOURCES cr10_study/main.cpp LIBS firmware_app firmware_config hal_host analysis Threads::Threads CLI11::CLI11)
target_compile_definitions(cr10-study PRIVATE CR10_BINARY_DIR="${CMAKE_BINARY_DIR}")

# cr10-plot: a figure of run logs (python3 + Debian's matplotlib). The script stays in the
# source tree next to the helpers it shares with plot_study.py; build/bin/cr10-plot links to it.
add_custom_target(cr10-plot ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/bin
  COMMAND ${CMAKE_COMMAND} -E create_symlink ${CMAKE_CURRENT_SOURCE_DIR}/plot/cr10_plot.py
          ${CMAKE_BINARY_DIR}/bin/cr10-plot
  BYPRODUCTS ${CMAKE_BINARY_DIR}/bin/cr10-plot
  COMMENT "cr10-plot -> tools/plot/cr10_plot.py")
