# Unit tests of the firmware libraries.
cr10_test(test_model_config SOURCES test_model_config.cpp LIBS firmware_config)
cr10_test(test_gamepad_config SOURCES test_gamepad_config.cpp LIBS firmware_config)
cr10_test(test_can_config SOURCES test_can_config.cpp LIBS firmware_config)
