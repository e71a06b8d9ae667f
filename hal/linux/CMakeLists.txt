# hal_linux: Linux device backends. May use hal_api, platform, libevdev, kernel headers.
add_library(hal_linux STATIC
  src/evdev_joystick.cpp
  src/input_devices.cpp
  src/link_runtime.cpp
  src/dobot_tcp_link.cpp
  src/socketcan_transport.cpp
  src/canopen_link.cpp
)
target_include_directories(hal_linux PUBLIC include)
target_link_libraries(hal_linux PUBLIC hal_api hal_codec PRIVATE platform PkgConfig::LIBEVDEV Threads::Threads)
cr10_set_warnings(hal_linux)
