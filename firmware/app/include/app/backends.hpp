#pragma once
// Backend selection from the command line: the joystick and robot-link specs every program
// accepts. This is composition-root code (the only place backends are chosen); it allocates.
//
//   --joystick pattern:NAME[,key=value...]   scripted operator (ellipse, figure-eight, sinusoid,
//                                            line, stop-and-go); keys: see pattern_spec_help()
//              session:FILE                  recorded session CSV (t_s,vx,vy,buttons)
//              evdev:PATH | evdev:name=TEXT | auto   a gamepad through libevdev
//              evemu:FILE                    an evemu-record file of a gamepad, replayed
//              operator:SHAPE[,key=value...] closed-loop simulated operator watching the TCP
//                                            (ellipse, figure-eight, sinusoid, tracing:FILE,
//                                            noise); needs --link sim; keys:
//                                            hal::tracking_spec_help()
//   --link     sim                           the simulated CR10 in lockstep
//              tcp:HOST[:v3|v4]              a CR10 controller over the Dobot TCP/IP protocol
//              can:IFACE                     CANopen CiA 402 drives over SocketCAN
#include <cstdint>
#include <memory>
#include <string>

#include "config/teleop_config.hpp"
#include "hal/joystick.hpp"
#include "hal/robot_link.hpp"

namespace cr10::hal {
class TcpObserver;  // hal_host/tcp_observer.hpp
}  // namespace cr10::hal

namespace cr10::app {

struct LinkSource {
  std::unique_ptr<hal::RobotLink> link;  //!< init()ed (connected), not yet activated
  bool lockstep = false;                 //!< true for the in-process simulation
  //! Set when make_link() failed because the robot did not answer (exit 1), not because the
  //! spec or its configuration was wrong (exit 2).
  bool connect_failed = false;
  //! The measured TCP of a simulated link, for closed-loop simulated operators; null for
  //! hardware links. Refers to `link`.
  std::shared_ptr<const hal::TcpObserver> observer;
};

struct JoystickSource {
  std::unique_ptr<hal::Joystick> joystick;  //!< init()ed
  double session_end_s = -1.0;              //!< end of a finite source [s]; < 0: live device
  std::shared_ptr<const hal::TcpObserver> observer;  //!< what an operator: source watches
};

//! Builds and init()s the joystick named by `spec`. False + message on any error (also for
//! operator:SHAPE, which needs the link: use the overload below).
[[nodiscard]] bool make_joystick(const std::string& spec, const config::TeleopConfig& config,
                                 std::uint64_t seed, JoystickSource& out, std::string& error);

//! As above, with the robot link the closed-loop operator (operator:SHAPE) watches; it needs a
//! link with an observer (--link sim). `link` must outlive out.joystick. Other specs ignore it.
[[nodiscard]] bool make_joystick(const std::string& spec, const config::TeleopConfig& config,
                                 std::uint64_t seed, const LinkSource& link, JoystickSource& out,
                                 std::string& error);

//! The keys accepted after pattern:NAME, one per line, for --help texts.
[[nodiscard]] const char* pattern_spec_help() noexcept;

//! Builds and init()s the robot link named by `spec`. `seed` seeds the simulated plant.
[[nodiscard]] bool make_link(const std::string& spec, const config::TeleopConfig& config,
                             std::uint64_t seed, LinkSource& out, std::string& error);

}  // namespace cr10::app
