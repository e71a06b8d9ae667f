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
