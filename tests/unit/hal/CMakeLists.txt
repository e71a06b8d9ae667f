# Unit tests of hal.
cr10_test(test_gamepad_decoder SOURCES test_gamepad_decoder.cpp LIBS hal_codec alloc_counter)
cr10_test(test_host_joystick SOURCES test_host_joystick.cpp LIBS hal_host alloc_counter)
cr10_test(test_dobot_codec SOURCES test_dobot_codec.cpp LIBS hal_codec)
cr10_test(test_dobot_link SOURCES test_dobot_link.cpp LIBS hal_linux hal_host hal_codec alloc_counter)
