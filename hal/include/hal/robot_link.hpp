#pragma once
// RobotLink: the connection to the robot's joint servo interface.
#include <string>

#include "hal/status.hpp"
#include "hal/types.hpp"

namespace cr10::hal {

//! Contract of every robot backend (DobotTcpLink, CanopenLink, SimRobotLink, ...).
//!
//! Lifecycle: init() connects (may block up to its configured timeouts, may allocate);
//! activate() enables the robot for servo streaming (blocking, outside the tick); then per tick
//! read() and write(); deactivate() disables streaming and leaves the robot stopped.
//! Threads: init/deactivate from the main thread; read/write from the tick thread only. The first
//! activate() runs on the main thread before the loop; a re-activation during a run runs on the
//! run loop's activation thread when activation_blocks() (app::LinkActivator: the tick keeps its
//! period meanwhile), else inline between two ticks.
//! A backend with I/O threads publishes feedback as a snapshot that read() copies without
//! blocking, and hands commands to its sender through a wait-free slot.
class RobotLink {
 public:
  virtual ~RobotLink() = default;

  //! Connects. Returns false and fills `error` with a message for the operator on failure.
  [[nodiscard]] virtual bool init(std::string& error) = 0;

  //! Clears errors, enables the robot and prepares servo streaming. Returns false with a
  //! message on failure (e.g. "Control Mode Is Not Tcp"). May be called again after a fault
  //! (the re-arm path) once the cause is gone.
  [[nodiscard]] virtual bool activate(std::string& error) = 0;

  //! True when activate() may take longer than a tick (it waits on the network or on drives)
  //! and is safe to run on another thread while read() and write() run on the tick thread; the
  //! run loop then re-activates on a thread of its own. False (the default): activate() is quick
  //! and touches state read() and write() use (a lockstep simulation), so it runs inline.
  [[nodiscard]] virtual bool activation_blocks() const noexcept { return false; }

  //! Copies the latest feedback into `out`. Non-blocking, no allocation, no exception.
  //! `now_ns` is the tick's monotonic time [ns]; a lockstep simulation advances to it.
  //! kOk: feedback valid (its age is out.receive_time_ns); kNoData: none yet; kNotReady: the robot
  //! is not enabled; kDisconnected/kFault: the link or robot failed, the core must stop and fault.
  [[nodiscard]] virtual DeviceStatus read(std::int64_t now_ns, RobotFeedback& out) noexcept = 0;

  //! Hands the current tick's validated joint target to the link. Non-blocking, no allocation.
  //! `sent_time_ns` receives the monotonic time the command left (or was queued to leave) [ns].
  //! A link that sends every N ticks keeps only the newest command; it never sends a stale one.
  [[nodiscard]] virtual DeviceStatus write(const ServoCommand& cmd,
                                           std::int64_t& sent_time_ns) noexcept = 0;

  //! Stops streaming and disables the robot. Idempotent.
  virtual void deactivate() noexcept = 0;

  //! A short human-readable description ("sim", "tcp:192.168.5.1 (V4)", "can:can0").
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

}  // namespace cr10::hal
