#pragma once
// RobotLink: the connection to the robot's joint servo interface.
#include <cstdint>
#include <string>

#include "hal/status.hpp"
#include "hal/types.hpp"

namespace cr10::hal {

//! Contract of every robot backend (DobotTcpLink, CanopenLink, SimRobotLink, ...).
//!
//! Lifecycle (as ros2_control's configure / activate / deactivate / shutdown / error):
//!   init()        connects (may block up to its configured timeouts, may allocate); once.
//!   activate()    enables the robot for servo streaming (blocking, outside the tick); clears a
//!                 latched fault when it succeeds. Called again to re-arm after a fault.
//!   read()/write() per tick.
//!   deactivate()  disables streaming and leaves the robot stopped; activate() may follow.
//!   shutdown()    stops and joins the backend's I/O threads, closes its transport; final.
//!   error state   a fault latches (fault() != kNone); read()/write() then report it until a
//!                 successful activate(). The first cause wins.
//! Threads: init/deactivate/shutdown from the main thread; read/write from the tick thread only.
//! The first activate() runs on the main thread before the loop; a re-activation during a run
//! runs on the run loop's activation thread when activation_blocks() (app::LinkActivator: the
//! tick keeps its period meanwhile), else inline between two ticks. fault() from any thread;
//! last_error() from any thread but the tick.
//! A backend with I/O threads publishes feedback as a snapshot that read() copies without
//! blocking, and hands commands to its sender through a wait-free slot (hal_linux LinkRuntime).
//!
//! Three words for three things:
//!   DeviceStatus  per call: what this read()/write() returned (status_of(fault()) while a fault
//!                 is latched, else no-data / not-ready / ok from the feedback).
//!   LinkFault     latched: why the link stopped (fault(), and RobotFeedback::link_fault as seen
//!                 by that read()). robot_side() tells the robot's own faults from the link's.
//!   FeedbackFaultBit  per frame: what the robot reports in this frame (alarm, not enabled,
//!                 drive fault) in RobotFeedback::fault_flags, latched or not.
//! Feedback age: a link never judges it; read() returns the newest frame with its receive time
//! and the control core's feedback watchdog (feedback_timeout_s) is the only one. A link that
//! loses its transport latches kLinkLost at once (a transport fact, not an age).
class RobotLink {
 public:
  virtual ~RobotLink() = default;

  //! Connects. Returns false and fills `error` with a message for the operator on failure.
  [[nodiscard]] virtual bool init(std::string& error) = 0;

  //! Clears errors, enables the robot and prepares servo streaming. Returns false with a
  //! message on failure (e.g. "Control Mode Is Not Tcp"). On success the latched fault is
  //! cleared. May be called again after a fault (the re-arm path) once the cause is gone.
  [[nodiscard]] virtual bool activate(std::string& error) = 0;

  //! True when activate() may take longer than a tick (it waits on the network or on drives)
  //! and is safe to run on another thread while read() and write() run on the tick thread; the
  //! run loop then re-activates on a thread of its own. False (the default): activate() is quick
  //! and touches state read() and write() use (a lockstep simulation), so it runs inline.
  [[nodiscard]] virtual bool activation_blocks() const noexcept { return false; }

  //! Copies the latest feedback into `out`. Non-blocking, no allocation, no exception.
  //! `now_ns` is the tick's monotonic time [ns]; a lockstep simulation advances to it.
  //! kOk: feedback valid (its age is now_ns - out.receive_time_ns, for the caller to judge);
  //! kNoData: none yet; kNotReady: the robot is not enabled; kDisconnected/kFault: a latched
  //! fault (out.link_fault says which), the core must stop and fault.
  //! Whatever the status, out.sent_sequence / out.sent_time_ns are the newest command that went
  //! out (0 / -1: none yet) and out.sent_count the commands sent so far: a backend with an I/O
  //! thread stamps the monotonic time its sender handed the command to the transport (TCP: the
  //! ServoJ bytes accepted by send(); CAN: the RPDOs queued), a lockstep simulation the
  //! simulated time it applied the target. A command superseded by a newer one before the
  //! sender took it is never sent and never reported.
  [[nodiscard]] virtual DeviceStatus read(std::int64_t now_ns, RobotFeedback& out) noexcept = 0;

  //! Hands the current tick's validated joint target to the link. Non-blocking, no allocation.
  //! It goes out later (an I/O thread) or at once (lockstep); read() reports when, by
  //! cmd.sequence. A link that sends every N ticks keeps only the newest command; it never
  //! sends a stale one. kNotReady before activate(); kDisconnected/kFault while a fault is
  //! latched.
  [[nodiscard]] virtual DeviceStatus write(const ServoCommand& cmd) noexcept = 0;

  //! Stops streaming and disables the robot. Idempotent.
  virtual void deactivate() noexcept = 0;

  //! Stops and joins the I/O threads and closes the transport; nothing may be called after it
  //! but fault(), last_error(), name() and shutdown() again. Idempotent; the destructor does it
  //! too. Main thread; blocks at most one I/O poll interval.
  virtual void shutdown() noexcept = 0;

  //! The latched cause (kNone when healthy). Any thread; wait-free, no allocation.
  [[nodiscard]] virtual LinkFault fault() const noexcept = 0;

  //! The latched cause's text (its own message, e.g. "ServoJ rejected: -40002 ...", or its
  //! describe() text and the backend's detail), followed by the last connection or activation
  //! error if there is one; without a fault, that error alone (empty if none). Cause and text are
  //! read together: a caller that saw fault() == X gets X's text, until activate() clears it.
  //! Any thread but the tick (allocates).
  [[nodiscard]] virtual std::string last_error() const = 0;

  //! A short human-readable description ("sim", "tcp:192.168.5.1 (V4)", "can:can0").
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

}  // namespace cr10::hal
