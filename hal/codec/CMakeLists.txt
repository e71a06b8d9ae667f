# hal_codec: pure protocol and input codecs (no I/O), shared by the Linux backends and the host HAL.
add_library(hal_codec STATIC
  src/dobot_command.cpp
  src/dobot_reply.cpp
  src/dobot_request.cpp
  src/dobot_frame.cpp
  src/dobot_config.cpp
  src/gamepad_decoder.cpp
  src/canopen.cpp
  src/canopen_config.cpp
)
target_include_directories(hal_codec PUBLIC include)
target_link_libraries(hal_codec PUBLIC hal_api)
cr10_set_warnings(hal_codec)
