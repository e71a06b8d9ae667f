# firmware_core: the tick, supervisor, fail-safe and records. May use control (control_q16 is part
# of the control layer: the Q16.16 shaper of shaping.arithmetic q16), hal_api, platform.
add_library(firmware_core STATIC
  core/src/control_core.cpp
  core/src/csv_logger.cpp
)
target_include_directories(firmware_core PUBLIC core/include)
target_link_libraries(firmware_core PUBLIC control control_q16 hal_api platform)
cr10_set_warnings(firmware_core)

add_subdirectory(config)

# firmware_app: backend factories and the run loop shared by the programs (composition code).
add_library(firmware_app STATIC
  app/src/runner.cpp
  app/src/backends.cpp
  app/src/preflight.cpp
  app/src/status_line.cpp
  app/src/telemetry.cpp
)
target_include_directories(firmware_app PUBLIC app/include)
target_link_libraries(firmware_app PUBLIC firmware_core firmware_config
                      PRIVATE hal_host hal_linux estimation platform)
cr10_set_warnings(firmware_app)

# Composition roots.
add_executable(cr10-teleop cr10_teleop_main.cpp)
target_link_libraries(cr10-teleop PRIVATE firmware_app firmware_config CLI11::CLI11)
cr10_set_warnings(cr10-teleop)
