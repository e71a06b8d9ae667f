# hal_host: simulated devices for the host HAL. May use hal_api, platform, control.
add_library(hal_host STATIC
  src/scripted_joystick.cpp
  src/replay_joystick.cpp
  src/evemu_joystick.cpp
  src/cr10_plant.cpp
  src/sim_robot_link.cpp
  src/dobot_controller_sim.cpp
  src/cia402_drive_sim.cpp
  src/target_path.cpp
  src/tracking_joystick.cpp
  src/sim_tcp_observer.cpp
)
target_include_directories(hal_host PUBLIC include)
target_link_libraries(hal_host PUBLIC hal_api hal_codec control PRIVATE platform)
cr10_set_warnings(hal_host)
