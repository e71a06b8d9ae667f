# firmware_config: YAML configuration loading (the only user of yaml-cpp) and checks of command-line values. Uses control and firmware_core (for CoreConfig).
add_library(firmware_config STATIC
  src/yaml_reader.cpp
  src/parameters.cpp
  src/model_config.cpp
  src/teleop_config.cpp
  src/gamepad_config.cpp
  src/can_config.cpp
  src/dobot_config.cpp
  src/argument_checks.cpp
)
target_include_directories(firmware_config PUBLIC include)
target_link_libraries(firmware_config PUBLIC yaml-cpp control firmware_core)
# The gamepad mapping and the robot-link sections read into the codecs' configuration structs
# (hal::GamepadMapping, hal::DobotLinkConfig, canopen::CanopenConfig): no backend is linked.
target_link_libraries(firmware_config PUBLIC hal_codec)
cr10_set_warnings(firmware_config)
