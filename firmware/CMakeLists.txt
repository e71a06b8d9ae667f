# firmware_core: the tick, supervisor, fail-safe and records. May use control, hal_api, platform.
add_library(firmware_core STATIC
  core/src/control_core.cpp
)
target_include_directories(firmware_core PUBLIC core/include)
target_link_libraries(firmware_core PUBLIC control hal_api platform)
cr10_set_warnings(firmware_core)

add_subdirectory(config)
