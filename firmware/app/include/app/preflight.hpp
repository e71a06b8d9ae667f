#pragma once
// Preflight of cr10-teleop (`cr10-teleop --check`): can this machine run the controller with the
// given configuration, joystick and robot link? Prints a table of checks, each either required
// (a failure makes the check fail) or advisory (reported, never fatal).
//
//   check        required when                 what
//   config       always                        the YAML file loads and validates
//   realtime     the link is hardware          enter_realtime() in a throw-away thread: SCHED_FIFO
//                (advisory for sim)            at the priority, mlockall, CPU pin; undone after
//   rt-limits    advisory                      RLIMIT_RTPRIO / RLIMIT_MEMLOCK, capabilities
//   kernel       advisory                      preemption model (PREEMPT_RT recommended)
//   cpu-isolation advisory                     isolated CPUs, and whether the tick's CPU is one
//   joystick     always                        gamepad found, readable, mapped axes and buttons
//                                              present (and the mapping in use); other sources
//                                              open
//   link         always                        sim: always reachable; tcp:HOST: TCP connect to
//                                              the dashboard and feedback ports; can:IFACE: the
//                                              interface exists
//   dialect      advisory (tcp only)           V3/V4 guessed from a listener on the V3 motion port
//
// Start-up code only: allocates, opens files and sockets, starts a short-lived thread. Nothing it
// changes outlives run_preflight() except the process's malloc tuning.
#include <cstdio>
#include <string>
#include <vector>

#include "platform/realtime.hpp"

namespace cr10::app {

//! Whether a check's failure fails the preflight.
enum class CheckNeed : unsigned char {
  kRequired,  //!< failure: the controller must not run
  kAdvisory,  //!< failure: reported as a warning
};

//! One row of the preflight table.
struct CheckRow {
  std::string name;  //!< "config", "realtime", ...
  CheckNeed need = CheckNeed::kRequired;
  bool ok = false;     //!< the check passed
  std::string detail;  //!< what was found, and on failure the fix; may span lines
};

//! What to check; the same specs cr10-teleop runs with.
struct PreflightOptions {
  std::string config_path;                        //!< YAML file; "" = built-in defaults
  std::string joystick_spec = "pattern:ellipse";  //!< --joystick
  std::string link_spec = "sim";                  //!< --link
  platform::RealtimeRequest realtime_request{};   //!< what --realtime would ask for
  bool try_realtime = true;        //!< run enter_realtime() in a probe thread (else limits only)
  double connect_timeout_s = 1.0;  //!< per TCP connect of a probe [s], (0, 30]
  // The Dobot ports probed are the configuration's (`link.dobot`, defaults DobotLinkConfig's),
  // the ones cr10-teleop would connect to.
  std::string input_dir = "/dev/input";  //!< where gamepads are looked for
};

//! The preflight's result.
struct PreflightReport {
  std::vector<CheckRow> rows;  //!< in the order of the table above

  //! True if every required row passed.
  [[nodiscard]] bool ok() const noexcept;
  //! The row named `name`, or nullptr.
  [[nodiscard]] const CheckRow* find(const std::string& name) const noexcept;
  //! Prints the table and a verdict line.
  void print(std::FILE* out) const;
};

//! Runs every check. Never throws; a check that cannot run is a failed row with the reason.
[[nodiscard]] PreflightReport run_preflight(const PreflightOptions& options);

//! Result of a TCP connect probe.
enum class PortProbe : unsigned char {
  kOpen,     //!< connect succeeded (the connection is closed again at once)
  kRefused,  //!< the host answered: nothing listens there
  kTimeout,  //!< no answer within the timeout (host down, cable, firewall, wrong subnet)
  kError,    //!< name resolution or socket error (see the message)
};

//! Connects to host:port with a timeout [s] and closes again. `message` says what happened.
//! Blocking for at most about timeout_s; start-up code only.
[[nodiscard]] PortProbe probe_tcp_port(const std::string& host, int port, double timeout_s,
                                       std::string& message);

}  // namespace cr10::app
