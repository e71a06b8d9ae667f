# Unit tests of hal.
cr10_test(test_gamepad_decoder SOURCES test_gamepad_decoder.cpp LIBS hal_codec alloc_counter)
cr10_test(test_dobot_codec SOURCES test_dobot_codec.cpp LIBS hal_codec)
cr10_test(test_dobot_frame_resync SOURCES test_dobot_frame_resync.cpp LIBS hal_codec)
cr10_test(test_host_joystick SOURCES test_host_joystick.cpp LIBS hal_host alloc_counter)
cr10_test(test_evemu_joystick SOURCES test_evemu_joystick.cpp LIBS hal_host alloc_counter)
cr10_test(test_evdev_joystick SOURCES test_evdev_joystick.cpp LIBS hal_linux PkgConfig::LIBEVDEV)
# Virtual-gamepad cases ([uinput], hidden from discovery): CTest shows them as skipped when the
# machine has no /dev/uinput.
add_test(NAME test_evdev_joystick:uinput COMMAND test_evdev_joystick "[uinput]")
set_tests_properties(test_evdev_joystick:uinput PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
cr10_test(test_dobot_link SOURCES test_dobot_link.cpp LIBS hal_linux hal_host hal_codec alloc_counter)
# The link runtime both real links share: fault latch, mailboxes, status mapping, I/O thread.
cr10_test(test_link_runtime SOURCES test_link_runtime.cpp
          LIBS hal_linux platform alloc_counter Threads::Threads)
cr10_test(test_host_plant SOURCES test_host_plant.cpp LIBS hal_host alloc_counter)
cr10_test(test_canopen_codec SOURCES test_canopen_codec.cpp LIBS hal_codec alloc_counter)
# The closed-loop simulated operator (docs/operator-model.md); beta from tools/analysis.
cr10_test(test_tracking_operator SOURCES test_tracking_operator.cpp
          LIBS hal_host analysis alloc_counter)
