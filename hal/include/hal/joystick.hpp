#pragma once
// Joystick: the operator's input device.
#include <string>

#include "hal/status.hpp"
#include "hal/types.hpp"

namespace cr10::hal {

//! Contract of every joystick backend (EvdevJoystick, ScriptedJoystick, ReplayJoystick, ...).
//!
//! Lifecycle: init() once, outside the tick; then read() once per tick; then shutdown().
//! Threads: init() and shutdown() from the main thread; read() from the tick thread only. A backend
//! with a device reader thread publishes a snapshot that read() copies without blocking.
//!
//! The robot link's rules (robot_link.hpp), where they apply to an input device:
//!   - one status vocabulary: DeviceStatus per read(); JoystickState::connected says whether the
//!     device is there. A joystick latches nothing: a device that comes back is reopened by its
//!     reader thread, and the core re-arms only after the operator's deadman release and press.
//!   - no activation: a joystick has nothing to enable; init() opens it, and reopening after an
//!     unplug happens off the tick, on the reader thread, never in read().
//!   - input age is the core's to judge (tick.input_timeout_s, the one input watchdog): read()
//!     returns the newest sample with its receive time, and a reader thread republishes an
//!     unchanged state (a stick at rest sends no events) so that a live device never looks stale.
//!   - shutdown() joins the reader thread; idempotent.
class Joystick {
 public:
  virtual ~Joystick() = default;

  //! Opens the device or source. May allocate, open files and start threads.
  //! Returns false and fills `error` with a message for the operator on failure.
  [[nodiscard]] virtual bool init(std::string& error) = 0;

  //! Copies the latest state into `out`. Non-blocking, no allocation, no exception.
  //! `now_ns` is the tick's monotonic time [ns]; simulated sources produce the sample for that
  //! time, device sources ignore it and report the sample's own receive time.
  //! Returns kOk with a state, kNoData before the first sample, kDisconnected when the device
  //! is gone (out.connected is false then), kFault on a device error.
  [[nodiscard]] virtual DeviceStatus read(std::int64_t now_ns, JoystickState& out) noexcept = 0;

  //! Stops reader threads and closes the device. Idempotent.
  virtual void shutdown() noexcept = 0;

  //! A short human-readable description ("pattern:ellipse", "evdev:/dev/input/event3").
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

}  // namespace cr10::hal
