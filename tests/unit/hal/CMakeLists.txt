# Unit tests of hal.
cr10_test(test_gamepad_decoder SOURCES test_gamepad_decoder.cpp LIBS hal_codec alloc_counter)
