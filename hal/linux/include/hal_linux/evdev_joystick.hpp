#pragma once
// EvdevJoystick: a gamepad on /dev/input/eventN read through libevdev by a reader thread.
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "hal/joystick.hpp"
#include "hal_codec/gamepad_decoder.hpp"

namespace cr10::hal {

//! Configuration of an EvdevJoystick.
struct EvdevOptions {
  //! Which device: "/dev/input/eventN" (a path, also /dev/input/by-id/...), "name=TEXT" (first
  //! suitable device whose name contains TEXT, case-insensitive) or "auto" (first suitable
  //! device: ABS_X and ABS_Y plus gamepad or joystick buttons, not an accelerometer).
  std::string device = "auto";
  GamepadMapping mapping{};  //!< axes, inversion, deadzone, buttons
  bool grab = false;         //!< EVIOCGRAB: no other program sees the pad's events
  //! The state is republished with a fresh receive time after this much silence [ns], so the
  //! core's input-age watchdog sees a live device whose stick simply rests. Range 5 ms .. 1 s.
  std::int64_t heartbeat_ns = 50'000'000;
  //! Interval between reopen attempts while the device is gone [ns]. Range 10 ms .. 10 s.
  std::int64_t reconnect_period_ns = 250'000'000;
  std::string input_dir = "/dev/input";  //!< directory scanned for event* nodes
};

//! Counters of the reader thread (monotonic, read from any thread).
struct EvdevStats {
  std::uint64_t frames = 0;       //!< SYN_REPORT frames decoded
  std::uint64_t sync_drops = 0;   //!< SYN_DROPPED resyncs (kernel buffer overflow)
  std::uint64_t heartbeats = 0;   //!< republished unchanged states
  std::uint64_t disconnects = 0;  //!< ENODEV or read errors
  std::uint64_t reconnects = 0;   //!< successful reopen after a disconnect
};

//! Joystick backend for Linux evdev gamepads (see hal::Joystick for the contract).
//!
//! A reader thread polls the non-blocking device, decodes events with GamepadDecoder (commit on
//! SYN_REPORT; on SYN_DROPPED the libevdev sync loop), and publishes each sample through a
//! seqlock that read() copies without blocking. On ENODEV the state becomes disconnected
//! (read() returns kDisconnected, connected = false, axes and buttons zero) and the thread
//! reopens the device when it comes back (same path or same device name); the new samples carry
//! higher sequence numbers. Re-arming after a reconnect is the core's job.
class EvdevJoystick final : public Joystick {
 public:
  explicit EvdevJoystick(EvdevOptions options);
  ~EvdevJoystick() override;
  EvdevJoystick(const EvdevJoystick&) = delete;
  EvdevJoystick& operator=(const EvdevJoystick&) = delete;

  //! Resolves and opens the device, reads its absinfo, starts the reader thread. Fails with an
  //! operator message: no device found, permission denied (input group / udev rule hint),
  //! device busy (grabbed), mapped axes missing, invalid mapping.
  [[nodiscard]] bool init(std::string& error) override;

  //! Copies the latest sample. Non-blocking (seqlock), no allocation; ignores `now_ns`.
  //! kNoData before init, kOk while connected, kDisconnected while the device is gone.
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, JoystickState& out) noexcept override;

  //! Stops the reader thread, releases a grab and closes the device. Idempotent.
  void shutdown() noexcept override;

  //! "evdev:/dev/input/event3 (Microsoft X-Box 360 pad)" after init, else "evdev:<spec>".
  [[nodiscard]] const char* name() const noexcept override;

  //! Reader thread counters. Any thread, no allocation.
  [[nodiscard]] EvdevStats stats() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

//! Builds an (uninitialized) EvdevJoystick from a spec: "evdev:/dev/input/eventN",
//! "evdev:name=TEXT", "evdev:auto" or "auto". Returns nullptr and sets `error` if the spec is not
//! an evdev spec or the mapping is invalid. Call init() on the result. Not for the tick.
[[nodiscard]] std::unique_ptr<Joystick> make_evdev_joystick(std::string_view spec,
                                                            const GamepadMapping& mapping,
                                                            std::string& error, bool grab = false);

}  // namespace cr10::hal
