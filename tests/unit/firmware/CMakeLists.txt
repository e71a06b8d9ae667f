# Unit tests of the firmware libraries.
cr10_test(test_model_config SOURCES test_model_config.cpp LIBS firmware_config)
cr10_test(test_gamepad_config SOURCES test_gamepad_config.cpp LIBS firmware_config)
cr10_test(test_can_config SOURCES test_can_config.cpp LIBS firmware_config)
cr10_test(test_teleop_config SOURCES test_teleop_config.cpp LIBS firmware_config)
# The parameter tables against validate(), the loader, the shipped files and docs/configuration.md.
cr10_test(test_parameters SOURCES test_parameters.cpp LIBS firmware_config)
# cr10-teleop run as a process (exit codes and messages of argument and configuration errors).
cr10_test(test_teleop_cli SOURCES test_teleop_cli.cpp)
add_dependencies(test_teleop_cli cr10-teleop)
target_compile_definitions(test_teleop_cli PRIVATE CR10_TELEOP_BIN="$<TARGET_FILE:cr10-teleop>")
