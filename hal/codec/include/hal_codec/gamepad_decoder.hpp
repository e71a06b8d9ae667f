#pragma once
// GamepadDecoder: Linux input events (evdev) -> normalized JoystickState. Pure, no I/O.
//
// Used by the Linux evdev backend (live device) and by the host evemu replay (recorded device),
// so both decode a stream in exactly the same way.
#include <linux/input-event-codes.h>

#include <array>
#include <cstdint>
#include <string_view>

#include "hal/types.hpp"
#include "hal_codec/field_range.hpp"

namespace cr10::hal {

//! Number of absolute axis codes (ABS_X .. ABS_MAX).
inline constexpr std::size_t kAbsAxisCount = ABS_CNT;
//! Number of key/button codes (KEY_RESERVED .. KEY_MAX).
inline constexpr std::size_t kKeyCodeCount = KEY_CNT;

//! One input event as read from /dev/input/eventN (struct input_event without the OS types).
struct InputEvent {
  std::int64_t time_ns = 0;  //!< event time, CLOCK_MONOTONIC [ns]
  std::uint16_t type = 0;    //!< EV_SYN, EV_KEY, EV_ABS, ...
  std::uint16_t code = 0;    //!< SYN_REPORT, BTN_TR, ABS_X, ...
  std::int32_t value = 0;    //!< raw value (axis position, 1/0 for keys)
};

//! Range and noise description of one absolute axis (struct input_absinfo, EVIOCGABS).
//! An axis with maximum <= minimum is treated as absent.
struct AxisInfo {
  int minimum = 0;     //!< smallest raw value
  int maximum = 0;     //!< largest raw value
  int flat = 0;        //!< raw half-width of the rest region (evdev does not apply it)
  int fuzz = 0;        //!< raw noise level; the kernel filters with it as hysteresis
  int resolution = 0;  //!< units per mm (or per radian); informative only
};

//! Absinfo of every axis code, indexed by ABS_* code.
using AxisTable = std::array<AxisInfo, kAbsAxisCount>;

//! How the deadzone is cut out of the stick's range.
enum class DeadzoneShape : std::uint8_t {
  kRadial,   //!< on the stick vector's length: no axis snapping, direction preserved (default)
  kPerAxis,  //!< on each axis separately: small off-axis motion snaps to the axis
};

//! Which device codes drive the logical joystick, and how raw values become [-1, 1].
//!
//! A code of -1 disables that input. Codes are the kernel's (linux/input-event-codes.h).
struct GamepadMapping {
  int axis_vx = ABS_X;     //!< absolute axis driving vx (left stick horizontal)
  int axis_vy = ABS_Y;     //!< absolute axis driving vy (left stick vertical)
  bool invert_vx = false;  //!< negate vx (evdev: ABS_X grows to the right)
  bool invert_vy = true;   //!< negate vy (evdev: ABS_Y grows downward; stick up = +vy)
  float deadzone = 0.1F;   //!< normalized deadzone in [0, 0.9]; output ramps 0 -> 1 outside it
  DeadzoneShape deadzone_shape = DeadzoneShape::kRadial;  //!< radial or per-axis deadzone
  int button_deadman = BTN_TR;                            //!< key held = deadman (right bumper)
  int button_mode_cycle = BTN_SELECT;  //!< key for the mode-cycle button (Back / Select / Share)
  int button_stop = BTN_EAST;          //!< key for the stop button (B on Xbox, circle on PS)
  int trigger_deadman = -1;  //!< analog axis that also holds the deadman (ABS_RZ, ABS_GAS, ...)
  float trigger_threshold =
      0.5F;                    //!< trigger press in [0.06, 0.99] above which the deadman is held
  bool hat_axes = true;        //!< ABS_HAT0X/Y and BTN_DPAD_* drive vx/vy while the stick is idle
  float hat_speed = 0.5F;      //!< magnitude of a digital hat command in [0, 1]
  bool software_fuzz = false;  //!< apply the kernel's fuzz filter here (for unfiltered sources)
};

//! Hysteresis of the analog trigger deadman: released below threshold minus this [normalized].
inline constexpr float kTriggerReleaseHysteresis = 0.05F;

//! The ranges of GamepadMapping's numeric fields, declared once: validate_mapping() checks them
//! and the configuration loader (section joystick.gamepad) reads with them.
namespace gamepad_ranges {
inline constexpr FieldRange kDeadzone{0.0, 0.9};
//! Above the release hysteresis (a trigger must be able to release) and below a full press.
inline constexpr FieldRange kTriggerThreshold{0.06, 0.99};
inline constexpr FieldRange kHatSpeed{0.0, 1.0};
}  // namespace gamepad_ranges

//! Checks a mapping's ranges. Returns nullptr if valid, else a message naming the field.
//! Not real-time relevant (pure, no allocation).
[[nodiscard]] const char* validate_mapping(const GamepadMapping& mapping) noexcept;

//! Result of feeding one event.
enum class FeedResult : std::uint8_t {
  kPending,    //!< applied to the open frame; nothing committed yet
  kCommitted,  //!< SYN_REPORT closed a frame: state() is a new sample
  kDiscarded,  //!< part of a dropped frame (after SYN_DROPPED) or ignored by the decoder
  kDropped,    //!< SYN_DROPPED: the open frame was discarded; resync from the device state
};

//! Decodes one gamepad's event stream. All methods noexcept, no allocation (fixed arrays).
//!
//! Frames: events change a pending frame; SYN_REPORT commits it (state() changes only then).
//! SYN_DROPPED discards the pending frame and every event up to and including the next
//! SYN_REPORT (kernel rule); the backend then resyncs from the device state (seed_*() and
//! commit(), or by feeding libevdev's sync deltas after discard_frame()).
//!
//! Normalization of a stick axis with absinfo (min, max, flat, fuzz): centre = (min+max)/2,
//! n = (v - centre) / ((max-min)/2) clamped to [-1, 1], so asymmetric ranges (0..255,
//! -32768..32767) are centred exactly. The deadzone used is the largest of the configured
//! deadzone, flat and fuzz (each relative to the half range), since evdev does not apply flat.
//! Outside the deadzone the output is rescaled, (|n| - dz) / (1 - dz), so it is continuous at
//! the deadzone edge and reaches 1 at full deflection; the stick vector is finally limited to
//! length 1 (so |(vx, vy)| <= 1 always, also at the corners of a square gate).
//! Triggers: t = (v - min - flat) / (max - min - flat) clamped to [0, 1].
//!
//! Threads: one thread at a time (the reader thread, or the tick for replay).
class GamepadDecoder {
 public:
  GamepadDecoder() noexcept;

  //! Sets the mapping and the device's absinfo; resets all state to rest (sequence kept).
  //! Returns false (and sets `error` to a static message) if the mapping is invalid or the
  //! mapped stick axes are absent from `axes`.
  [[nodiscard]] bool configure(const GamepadMapping& mapping, const AxisTable& axes,
                               const char** error = nullptr) noexcept;

  //! Applies one event. Returns what happened (see FeedResult). Real-time safe.
  FeedResult feed(const InputEvent& ev) noexcept;

  //! Sets an axis' raw value in both the pending and the committed frame (device resync).
  void seed_axis(std::uint16_t code, std::int32_t value) noexcept;

  //! Sets a key's state in both the pending and the committed frame (device resync).
  void seed_key(std::uint16_t code, bool pressed) noexcept;

  //! Discards the pending frame and leaves the dropped-frame state (libevdev resync start).
  void discard_frame() noexcept;

  //! Commits the current raw values as a new sample stamped `time_ns` [ns] (after seeding).
  void commit(std::int64_t time_ns) noexcept;

  //! The last committed sample (sequence 0 until the first commit).
  [[nodiscard]] const JoystickState& state() const noexcept { return state_; }

  //! Normalized stick value of an axis code in [-1, 1] (before deadzone), 0 if absent.
  [[nodiscard]] float normalized_axis(std::uint16_t code) const noexcept;

  //! Normalized trigger value of an axis code in [0, 1], 0 if absent.
  [[nodiscard]] float normalized_trigger(std::uint16_t code) const noexcept;

  //! True while events are being discarded after SYN_DROPPED.
  [[nodiscard]] bool dropping() const noexcept { return dropping_; }

  //! Number of SYN_DROPPED events seen.
  [[nodiscard]] std::uint64_t dropped_count() const noexcept { return dropped_count_; }

  //! Number of frames committed.
  [[nodiscard]] std::uint64_t frame_count() const noexcept { return frame_count_; }

 private:
  using KeyBits = std::array<std::uint64_t, (kKeyCodeCount + 63) / 64>;

  void compute(std::int64_t time_ns) noexcept;
  [[nodiscard]] static bool key(const KeyBits& bits, int code) noexcept;
  static void set_key(KeyBits& bits, int code, bool pressed) noexcept;

  GamepadMapping mapping_{};
  AxisTable axes_{};
  std::array<std::int32_t, kAbsAxisCount> raw_{};        // pending frame
  std::array<std::int32_t, kAbsAxisCount> committed_{};  // last committed frame
  KeyBits keys_{};
  KeyBits committed_keys_{};
  JoystickState state_{};
  bool dropping_ = false;
  bool trigger_held_ = false;
  std::uint64_t dropped_count_ = 0;
  std::uint64_t frame_count_ = 0;
};

//! Kernel code of a gamepad input by its name ("BTN_TR", "ABS_RZ", "BTN_SOUTH", "BTN_A").
//! Covers the gamepad, joystick and axis codes; sets `code` and returns true if known.
[[nodiscard]] bool gamepad_code_from_name(std::string_view name, int& code) noexcept;

//! Name of a gamepad key or axis code ("BTN_TR"), or nullptr if not in the table.
//! `is_axis` selects the ABS_* table, else the BTN_* table.
[[nodiscard]] const char* gamepad_code_name(int code, bool is_axis) noexcept;

}  // namespace cr10::hal
