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
//!   request_activation()  asks the link to enable the robot for servo streaming and returns at
//!                 once (wait-free, no allocation): the work (connect, ClearError/EnableRobot,
//!                 the CANopen bring-up) runs on the backend's own thread, or at once in a
//!                 lockstep simulation. Its progress and result arrive through read()
//!                 (RobotFeedback::activation: kActivating, then kActive or kFailed) and
//!                 activation(). Success clears a latched fault. Asked again to re-arm after a
//!                 fault: the control core asks from its tick, so the tick never waits on it.
//!   read()/write() per tick.
//!   deactivate()  disables streaming and leaves the robot stopped (waits for an activation in
//!                 progress first); an activation may follow.
//!   shutdown()    stops and joins the backend's I/O threads, closes its transport; final.
//!   error state   a fault latches (fault() != kNone); read()/write() then report it until a
//!                 successful activation. The first cause wins.
//! Threads: init/deactivate/shutdown from the main thread; read/write/request_activation from the
//! tick thread only (request_activation also from the main thread before the loop, see
//! activate_and_wait() in hal/link_activation.hpp). fault(), activation() from any thread;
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

  //! Starts an activation (clear errors, enable the robot, prepare servo streaming; a link
  //! whose transport is down connects again first) and returns at once. While one runs, a
  //! request is the same request. From the call on, activation() and every read() report
  //! kActivating until the result: kActive (the latched fault is cleared, write() accepts
  //! commands) or kFailed (last_error() has the message, e.g. "Control Mode Is Not Tcp"). The
  //! link refuses (kFailed at once) before init() or after shutdown(). Wait-free, no
  //! allocation, no exception.
  virtual void request_activation() noexcept = 0;

  //! Where the last requested activation stands. Any thread; wait-free.
  [[nodiscard]] virtual LinkActivation activation() const noexcept = 0;

  //! Copies the latest feedback into `out`. Non-blocking, no allocation, no exception.
  //! `now_ns` is the tick's monotonic time [ns]; a lockstep simulation advances to it.
  //! kOk: feedback valid (its age is now_ns - out.receive_time_ns, for the caller to judge);
  //! kNoData: none yet; kNotReady: the robot is not enabled; kDisconnected/kFault: a latched
  //! fault (out.link_fault says which), the core must stop and fault. Whatever the status,
  //! out.activation is activation() at this call.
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
  //! sends a stale one. kNotReady until an activation succeeded; kDisconnected/kFault while a
  //! fault is latched.
  [[nodiscard]] virtual DeviceStatus write(const ServoCommand& cmd) noexcept = 0;

  //! Stops streaming and disables the robot; activation() becomes kInactive. Waits for an
  //! activation in progress (bounded by the link's own timeouts) first. Main thread. Idempotent.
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
  //! read together: a caller that saw fault() == X gets X's text, until an activation clears it.
  //! Any thread but the tick (allocates).
  [[nodiscard]] virtual std::string last_error() const = 0;

  //! A short human-readable description ("sim", "tcp:192.168.5.1 (V4)", "can:can0").
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

}  // namespace cr10::hal
